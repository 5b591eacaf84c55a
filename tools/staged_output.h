// An output directory written all at once (CONTRACTS.md: nothing is written
// to an output path unless the command succeeds). Files go to a staging
// directory beside the target; Commit() moves it into place, replacing an
// earlier output of the same kind (recognised by its marker file); without
// Commit() the destructor removes the staging directory. Used by `run`,
// `compare` and `sweep`. A resumable output (compare) keeps its staging
// directory when the command fails or is interrupted, so that a rerun of
// the same request can reuse the runs it holds.
#ifndef AUVSLAM_TOOLS_STAGED_OUTPUT_H_
#define AUVSLAM_TOOLS_STAGED_OUTPUT_H_

#include <filesystem>
#include <memory>
#include <string>

#include "datasets/status.h"

namespace auvslam {

class StagedOutput {
 public:
  // Refuses an existing, non-empty `out_dir` without `marker` in it (it is
  // not an earlier output of this kind); `kind` names it in the message.
  static Status Begin(const std::string& out_dir, const std::string& marker,
                      const std::string& kind,
                      std::unique_ptr<StagedOutput>* out);
  // The same with the staging directory ".NAME.partial" beside the target,
  // kept (not emptied) if it exists and never removed without Commit().
  static Status BeginResumable(const std::string& out_dir,
                               const std::string& marker,
                               const std::string& kind,
                               std::unique_ptr<StagedOutput>* out);
  ~StagedOutput();
  StagedOutput(const StagedOutput&) = delete;
  StagedOutput& operator=(const StagedOutput&) = delete;

  const std::filesystem::path& staging() const { return staging_; }
  const std::filesystem::path& target() const { return target_; }
  Status Commit();

 private:
  StagedOutput() = default;
  static Status Start(const std::string& out_dir, const std::string& marker,
                      const std::string& kind, bool resumable,
                      std::unique_ptr<StagedOutput>* out);
  std::filesystem::path target_, staging_;
  bool committed_ = false, resumable_ = false;
};

// Where a run stopped early (its memory budget) writes its outputs
// instead of `out_dir`: OUT_DIR.partial; and whether `dir` is such a
// directory (it holds no complete run).
std::string PartialOutputDir(const std::string& out_dir);
bool IsPartialOutputDir(const std::filesystem::path& dir);
// Whether `name` is the staging directory of a non-resumable StagedOutput
// (left behind only by a process that was killed).
bool IsStagingName(const std::string& name);

}  // namespace auvslam

#endif  // AUVSLAM_TOOLS_STAGED_OUTPUT_H_
