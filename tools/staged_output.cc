#include "tools/staged_output.h"

#include <unistd.h>

namespace auvslam {
namespace fs = std::filesystem;
namespace {
constexpr char kPartial[] = ".partial";
constexpr char kWriting[] = ".writing-";
}  // namespace

std::string PartialOutputDir(const std::string& out_dir) {
  std::string dir = out_dir;
  while (!dir.empty() && dir.back() == '/') dir.pop_back();
  return dir + kPartial;
}

bool IsPartialOutputDir(const fs::path& dir) {
  const std::string name = dir.filename().string();
  const size_t n = sizeof(kPartial) - 1;
  return name.size() > n && name.compare(name.size() - n, n, kPartial) == 0;
}

bool IsStagingName(const std::string& name) {
  return name.find(kWriting) != std::string::npos;
}

Status StagedOutput::Begin(const std::string& out_dir,
                           const std::string& marker, const std::string& kind,
                           std::unique_ptr<StagedOutput>* out) {
  return Start(out_dir, marker, kind, /*resumable=*/false, out);
}

Status StagedOutput::BeginResumable(const std::string& out_dir,
                                    const std::string& marker,
                                    const std::string& kind,
                                    std::unique_ptr<StagedOutput>* out) {
  return Start(out_dir, marker, kind, /*resumable=*/true, out);
}

Status StagedOutput::Start(const std::string& out_dir,
                           const std::string& marker, const std::string& kind,
                           bool resumable, std::unique_ptr<StagedOutput>* out) {
  std::error_code ec;
  if (fs::exists(out_dir, ec) && !fs::is_empty(out_dir, ec) &&
      !fs::exists(fs::path(out_dir) / marker, ec))
    return Status::InvalidInput(out_dir + ": exists, is not empty and is not " +
                                kind + "; refusing to replace it");
  std::unique_ptr<StagedOutput> o(new StagedOutput());
  fs::path target = fs::absolute(out_dir).lexically_normal();
  if (!target.has_filename()) target = target.parent_path();  // "dir/"
  o->target_ = target;
  o->resumable_ = resumable;
  o->staging_ =
      target.parent_path() /
      ("." + target.filename().string() +
       (resumable ? kPartial : kWriting + std::to_string(::getpid())));
  if (!resumable) fs::remove_all(o->staging_, ec);
  fs::create_directories(o->staging_, ec);
  if (ec)
    return Status::RunFailed(o->staging_.string() +
                             ": cannot create: " + ec.message());
  *out = std::move(o);
  return Status::Ok();
}

Status StagedOutput::Commit() {
  std::error_code ec;
  fs::path old;
  if (fs::exists(target_, ec)) {
    old = target_.parent_path() / ("." + target_.filename().string() + ".old-" +
                                   std::to_string(::getpid()));
    fs::remove_all(old, ec);
    fs::rename(target_, old, ec);
  }
  fs::rename(staging_, target_, ec);
  if (ec)
    return Status::RunFailed(
        target_.string() +
        ": cannot move the output into place: " + ec.message());
  committed_ = true;
  if (!old.empty()) fs::remove_all(old, ec);
  return Status::Ok();
}

StagedOutput::~StagedOutput() {
  if (committed_ || resumable_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

}  // namespace auvslam
