// Whole-dataset access: the merged, time-ordered event stream (reader), the
// writer that every importer and the simulator use, and validation.
#ifndef AUVSLAM_DATASETS_DATASET_H_
#define AUVSLAM_DATASETS_DATASET_H_

#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "datasets/manifest.h"
#include "datasets/stream_io.h"

namespace auvslam {

struct Event {
  StreamKind stream = StreamKind::kDvl;
  Record record;
  Time t() const { return RecordTime(record); }
};

// Streams all of a dataset's files as one time-ordered sequence of events
// (ties broken by StreamKind order, then file order). Holds one pending
// record per stream: memory does not grow with the mission length.
class DatasetReader {
 public:
  // Opens `dir` (reads the manifest, opens every stream). `streams`, if not
  // empty, restricts reading to those kinds (others are not opened).
  static std::unique_ptr<DatasetReader> Open(
      const std::string& dir, Status* status,
      const std::vector<StreamKind>& streams = {});
  // The same with the manifest already read (Dataset::Read).
  static std::unique_ptr<DatasetReader> Open(
      const std::string& dir, const Manifest& manifest, Status* status,
      const std::vector<StreamKind>& streams = {});

  const Manifest& manifest() const { return manifest_; }
  const std::string& dir() const { return dir_; }
  // Next event in time order; false at the end or on an error (status()).
  bool Next(Event* event);
  const Status& status() const { return status_; }

 private:
  DatasetReader() = default;
  struct Source {
    std::unique_ptr<StreamReader> reader;
    Record pending;
    bool has_pending = false;
  };
  bool Refill(Source* s);

  std::string dir_;
  Manifest manifest_;
  std::vector<Source> sources_;
  Status status_;
};

// A dataset opened once per run and passed by reference to the frontend,
// the backends (BackendContext) and the evaluation: its directory, its
// manifest (read and checked once, by Open) and its ground truth (read once,
// on first use). Stream readers are made from it without reading the
// manifest again.
class Dataset {
 public:
  // Reads and checks `dir`'s manifest; nullptr with the manifest's error.
  static std::unique_ptr<Dataset> Open(const std::string& dir, Status* status);
  Dataset(const Dataset&) = delete;
  Dataset& operator=(const Dataset&) = delete;

  const std::string& dir() const { return dir_; }
  const Manifest& manifest() const { return manifest_; }
  // A new time-ordered reader from the first record, over `streams` (every
  // stream when empty).
  std::unique_ptr<DatasetReader> Read(
      Status* status, const std::vector<StreamKind>& streams = {}) const;
  // The ground-truth stream (groundtruth.tum) whole, as written; empty when
  // the dataset has none. Read on the first call and kept (thread-safe);
  // every call sets *status to the reading's outcome (empty on an error).
  const std::vector<GroundTruthPose>& GroundTruth(Status* status) const;

 private:
  Dataset() = default;
  std::string dir_;
  Manifest manifest_;
  mutable std::once_flag ground_truth_once_;
  mutable std::vector<GroundTruthPose> ground_truth_;
  mutable Status ground_truth_status_;
};

// Writes a dataset into `dir` atomically: files go to a staging directory
// beside it, and Finish() renames it into place, so a failed or interrupted
// run leaves no partial dataset. An existing `dir` is replaced only if it is
// empty or is itself a dataset (has a dataset.yaml).
class DatasetWriter {
 public:
  static std::unique_ptr<DatasetWriter> Create(const std::string& dir,
                                               const Manifest& manifest,
                                               Status* status);
  ~DatasetWriter();  // removes the staging directory unless Finish() succeeded

  // Appends to the stream of `kind`, which must be in the manifest.
  Status Write(StreamKind kind, const Record& record);
  // Typed helpers for the common streams.
  Status Write(const GroundTruthPose& r) {
    return Write(StreamKind::kGroundTruth, r);
  }
  Status Write(const DvlRecord& r) { return Write(StreamKind::kDvl, r); }
  Status Write(const AttitudeRecord& r) {
    return Write(StreamKind::kAttitude, r);
  }
  Status Write(const DepthRecord& r) { return Write(StreamKind::kDepth, r); }
  Status Write(const LblRangeRecord& r) { return Write(StreamKind::kLbl, r); }
  Status Write(const LandmarkObservation& r) {
    return Write(StreamKind::kLandmarks, r);
  }
  Status Write(const Odometry2dRecord& r) {
    return Write(StreamKind::kOdometry2d, r);
  }
  Status Write(const MultibeamPing& r) {
    return Write(StreamKind::kMultibeam, r);
  }
  Status Write(const FlsScan& r) { return Write(StreamKind::kFls, r); }
  Status Write(const RangeScan2d& r) { return Write(StreamKind::kScan2d, r); }
  Status Write(const IceTruthRecord& r) {
    return Write(StreamKind::kIceTruth, r);
  }
  Status Write(const PositionFixRecord& r) {
    return Write(r.source == PositionFixRecord::Source::kGps
                     ? StreamKind::kGps
                     : StreamKind::kUsbl,
                 r);
  }
  // Closes the files, writes dataset.yaml and moves the dataset into place.
  Status Finish();

 private:
  DatasetWriter() = default;
  std::string dir_, staging_;
  Manifest manifest_;
  std::vector<std::unique_ptr<StreamWriter>> writers_;  // indexed by StreamKind
  bool finished_ = false;
};

// One line of `auvslam validate` per stream.
struct StreamSummary {
  StreamKind kind;
  std::string file;
  long records = 0;
  double t_first_s = 0, t_last_s = 0;
  long items = 0;  // beams (multibeam, fls, scan2d); 0 for other streams
  std::string ToString() const;
};

// Reads every record of every stream and checks it against format v1.
Status ValidateDataset(const std::string& dir,
                       std::vector<StreamSummary>* summaries);

// Writes `content` to `path` atomically (temporary file in the same folder,
// then rename): the rule for every output file of auvslam.
Status WriteFileAtomically(const std::string& path, const std::string& content);
// The same for a file made of `head` and then `count` pieces, never held
// whole: append(k, &buffer) adds piece k (k < count) to a buffer that is
// written out each time it reaches a megabyte.
Status WriteFileAtomically(
    const std::string& path, const std::string& head, size_t count,
    const std::function<void(size_t, std::string*)>& append);
// The last step of an atomic write: renames the finished temporary file
// `tmp` to `path`, removing `tmp` if that fails.
Status RenameIntoPlace(const std::string& tmp, const std::string& path);

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_DATASET_H_
