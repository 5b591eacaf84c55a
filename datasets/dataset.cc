#include "datasets/dataset.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "datasets/number_format.h"

namespace auvslam {
namespace fs = std::filesystem;

// ------------------------------------------------------------ reader

std::unique_ptr<DatasetReader> DatasetReader::Open(
    const std::string& dir, Status* status,
    const std::vector<StreamKind>& streams) {
  Manifest manifest;
  *status = ReadManifest(dir, &manifest);
  if (!status->ok()) return nullptr;
  return Open(dir, manifest, status, streams);
}

std::unique_ptr<DatasetReader> DatasetReader::Open(
    const std::string& dir, const Manifest& manifest, Status* status,
    const std::vector<StreamKind>& streams) {
  std::unique_ptr<DatasetReader> r(new DatasetReader());
  r->dir_ = dir;
  r->manifest_ = manifest;
  for (const StreamInfo& info : r->manifest_.streams) {
    if (!streams.empty() &&
        std::find(streams.begin(), streams.end(), info.kind) == streams.end())
      continue;
    Source src;
    src.reader = StreamReader::Open(dir, info, r->manifest_, status);
    if (!src.reader) return nullptr;
    r->sources_.push_back(std::move(src));
  }
  // Tie-break order: stream kind, then manifest order (stable sort).
  std::stable_sort(r->sources_.begin(), r->sources_.end(),
                   [](const Source& a, const Source& b) {
                     return static_cast<int>(a.reader->kind()) <
                            static_cast<int>(b.reader->kind());
                   });
  for (Source& s : r->sources_) {
    if (!r->Refill(&s)) {
      *status = r->status_;
      return nullptr;
    }
  }
  *status = Status::Ok();
  return r;
}

bool DatasetReader::Refill(Source* s) {
  s->has_pending = s->reader->Next(&s->pending);
  if (!s->has_pending && !s->reader->status().ok()) {
    status_ = s->reader->status();
    return false;
  }
  return true;
}

bool DatasetReader::Next(Event* event) {
  if (!status_.ok()) return false;
  Source* best = nullptr;
  for (Source& s : sources_) {
    if (!s.has_pending) continue;
    if (!best || RecordTime(s.pending) < RecordTime(best->pending)) best = &s;
  }
  if (!best) return false;
  event->stream = best->reader->kind();
  event->record = std::move(best->pending);
  return Refill(best);
}

// ------------------------------------------------------------ dataset

std::unique_ptr<Dataset> Dataset::Open(const std::string& dir, Status* status) {
  std::unique_ptr<Dataset> d(new Dataset());
  d->dir_ = dir;
  *status = ReadManifest(dir, &d->manifest_);
  if (!status->ok()) return nullptr;
  return d;
}

std::unique_ptr<DatasetReader> Dataset::Read(
    Status* status, const std::vector<StreamKind>& streams) const {
  return DatasetReader::Open(dir_, manifest_, status, streams);
}

const std::vector<GroundTruthPose>& Dataset::GroundTruth(Status* status) const {
  std::call_once(ground_truth_once_, [this] {
    if (!manifest_.Has(StreamKind::kGroundTruth)) return;
    auto reader = Read(&ground_truth_status_, {StreamKind::kGroundTruth});
    if (!reader) return;
    Event e;
    while (reader->Next(&e))
      ground_truth_.push_back(std::get<GroundTruthPose>(e.record));
    ground_truth_status_ = reader->status();
    if (!ground_truth_status_.ok()) ground_truth_.clear();
  });
  *status = ground_truth_status_;
  return ground_truth_;
}

// ------------------------------------------------------------ writer

namespace {
std::string StagingName(const std::string& dir, const char* what) {
  const fs::path p = fs::absolute(fs::path(dir)).lexically_normal();
  const std::string base = p.has_filename()
                               ? p.filename().string()
                               : p.parent_path().filename().string();
  return (p.has_filename() ? p.parent_path() : p.parent_path().parent_path())
             .string() +
         "/." + base + "." + what + "-" + std::to_string(::getpid());
}
}  // namespace

std::unique_ptr<DatasetWriter> DatasetWriter::Create(const std::string& dir,
                                                     const Manifest& manifest,
                                                     Status* status) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) {
      *status = Status::InvalidInput(dir + ": exists and is not a directory");
      return nullptr;
    }
    if (!fs::is_empty(dir, ec) &&
        !fs::exists(fs::path(dir) / "dataset.yaml", ec)) {
      *status = Status::InvalidInput(
          dir +
          ": directory is not empty and is not a dataset; refusing "
          "to replace it");
      return nullptr;
    }
  }
  std::unique_ptr<DatasetWriter> w(new DatasetWriter());
  w->dir_ = dir;
  w->manifest_ = manifest;
  w->staging_ = StagingName(dir, "writing");
  fs::remove_all(w->staging_, ec);
  if (!fs::create_directories(w->staging_, ec)) {
    *status = Status::RunFailed(w->staging_ +
                                ": cannot create directory: " + ec.message());
    return nullptr;
  }
  w->writers_.resize(kNumStreamKinds);
  for (const StreamInfo& info : manifest.streams) {
    auto& slot = w->writers_[static_cast<int>(info.kind)];
    if (slot) {
      *status = Status::InvalidInput(std::string("manifest lists stream '") +
                                     StreamName(info.kind) + "' twice");
      return nullptr;
    }
    slot = StreamWriter::Create(w->staging_, info, status);
    if (!slot) return nullptr;
  }
  *status = Status::Ok();
  return w;
}

DatasetWriter::~DatasetWriter() {
  if (!finished_) {
    std::error_code ec;
    writers_.clear();
    fs::remove_all(staging_, ec);
  }
}

Status DatasetWriter::Write(StreamKind kind, const Record& record) {
  auto& w = writers_[static_cast<int>(kind)];
  if (!w) {
    return Status::InvalidInput(std::string("stream '") + StreamName(kind) +
                                "' is not in the dataset manifest");
  }
  return w->Write(record);
}

Status DatasetWriter::Finish() {
  for (auto& w : writers_) {
    if (!w) continue;
    Status s = w->Close();
    if (!s.ok()) return s;
  }
  {
    std::ofstream out(staging_ + "/dataset.yaml", std::ios::binary);
    out << ManifestToYaml(manifest_);
    if (!out)
      return Status::RunFailed(staging_ + "/dataset.yaml: write failed");
  }
  std::error_code ec;
  std::string old;
  if (fs::exists(dir_, ec)) {
    old = StagingName(dir_, "old");
    fs::remove_all(old, ec);
    fs::rename(dir_, old, ec);
    if (ec)
      return Status::RunFailed(dir_ + ": cannot replace: " + ec.message());
  }
  fs::rename(staging_, dir_, ec);
  if (ec)
    return Status::RunFailed(
        dir_ + ": cannot move dataset into place: " + ec.message());
  if (!old.empty()) fs::remove_all(old, ec);
  finished_ = true;
  return Status::Ok();
}

// ------------------------------------------------------------ validation

std::string StreamSummary::ToString() const {
  std::ostringstream o;
  o << StreamName(kind) << " (" << file << "): " << records << " records";
  if (records > 0) {
    o << ", t " << FormatDouble(t_first_s) << " .. " << FormatDouble(t_last_s)
      << " s";
    if (records > 1 && t_last_s > t_first_s) {
      char rate[32];
      std::snprintf(rate, sizeof(rate), "%.3g",
                    (records - 1) / (t_last_s - t_first_s));
      o << ", " << rate << " Hz";
    }
  }
  if (items > 0) o << ", " << items << " beams";
  return o.str();
}

Status ValidateDataset(const std::string& dir,
                       std::vector<StreamSummary>* summaries) {
  Manifest manifest;
  Status s = ReadManifest(dir, &manifest);
  if (!s.ok()) return s;
  summaries->clear();
  for (const StreamInfo& info : manifest.streams) {
    auto reader = StreamReader::Open(dir, info, manifest, &s);
    if (!reader) return s;
    StreamSummary sum;
    sum.kind = info.kind;
    sum.file = info.file;
    Record r;
    while (reader->Next(&r)) {
      const double t = RecordTime(r).seconds();
      if (sum.records == 0) sum.t_first_s = t;
      sum.t_last_s = t;
      ++sum.records;
      if (auto* p = std::get_if<MultibeamPing>(&r))
        sum.items += static_cast<long>(p->beams.size());
      if (auto* f = std::get_if<FlsScan>(&r))
        sum.items += static_cast<long>(f->bearing_rad.size());
      if (auto* c = std::get_if<RangeScan2d>(&r))
        sum.items += static_cast<long>(c->ranges_m.size());
    }
    if (!reader->status().ok()) return reader->status();
    summaries->push_back(sum);
  }
  return Status::Ok();
}

Status WriteFileAtomically(const std::string& path,
                           const std::string& content) {
  return WriteFileAtomically(path, content, 0, nullptr);
}

Status WriteFileAtomically(
    const std::string& path, const std::string& head, size_t count,
    const std::function<void(size_t, std::string*)>& append) {
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return Status::RunFailed(path + ": cannot create file");
    out.write(head.data(), static_cast<std::streamsize>(head.size()));
    std::string text;
    for (size_t k = 0; k < count; ++k) {
      append(k, &text);
      if (text.size() >= (1u << 20) || k + 1 == count) {
        out.write(text.data(), static_cast<std::streamsize>(text.size()));
        text.clear();
      }
    }
    out.flush();
    if (!out) {
      out.close();
      std::remove(tmp.c_str());
      return Status::RunFailed(path + ": write failed");
    }
  }
  return RenameIntoPlace(tmp, path);
}

Status RenameIntoPlace(const std::string& tmp, const std::string& path) {
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    return Status::RunFailed(path +
                             ": cannot rename temporary file into place");
  }
  return Status::Ok();
}

}  // namespace auvslam
