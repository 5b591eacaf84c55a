// The frontend's output recorded once and replayed by every run of a
// comparison (compare: one recording per dataset realisation, in its
// staging directory; sweep: one per dataset and distinct frontend options,
// tools/sweep.h), so the dead reckoning runs once instead of once per
// backend and seed. A recording holds the dead-reckoning increments and
// where the other events fall between them; a replay reads the dataset's
// observation streams (pings, scans, fixes, ranges, landmarks) and merges
// them with the recorded increments and the constraints: the same events,
// in the same order, bit for bit, as Frontend::Run.
//
// The file (CSV, format 1; doubles written to read back to the same bits):
//   # auvslam frontend recording
//   # format: 1
//   # dataset: NAME FINGERPRINT   (dataset.yaml and the stream files' sizes)
//   # frontend: FINGERPRINT       (frontend options, start pose, constraints)
//   t_from,t_to,dx,dy,dyaw,dz,c11,...,c44,roll,pitch,yaw,depth,depth_std,
//   yaw_std,u,v,w,anchor,constraint,observations
// one row per increment: the increment (its 4x4 covariance over
// [dx, dy, dz, dyaw] row by row, all 16 entries), the DR state at t_to,
// the anchor flag, the index of the constraint that follows it (in t_to
// order, -1 for none) and the number of observations that precede it
// (after the previous increment and its constraint). The last line,
//   # end: mode=M increments=N trailing_observations=N events_in=N
//          dvl_updates=N attitude_updates=N depth_updates=N odometry_records=N
// (one line) gives the observations after the last increment and the
// frontend's summary; a file without it is refused as truncated.
#ifndef AUVSLAM_FRONTEND_FRONTEND_RECORDING_H_
#define AUVSLAM_FRONTEND_FRONTEND_RECORDING_H_

#include <string>
#include <vector>

#include "frontend/frontend.h"

namespace auvslam {

constexpr int kFrontendRecordingFormat = 1;

// What a recording must match to be replayed: the dataset (its name and a
// fingerprint of dataset.yaml and its stream files' names and sizes) and
// the frontend (a fingerprint of the options, the start pose and the
// constraints).
struct FrontendRecordingKey {
  std::string dataset_name;
  std::string dataset;   // 16 hex digits
  std::string frontend;  // 16 hex digits
};
Status MakeFrontendRecordingKey(const Dataset& dataset,
                                const FrontendOptions& options,
                                const StartPose& start,
                                const std::vector<LoopConstraint>& constraints,
                                FrontendRecordingKey* key);

// Runs the frontend on the dataset once and writes its recording to `path`
// atomically (streamed through a temporary file beside it).
Status RecordFrontend(const Dataset& dataset, const FrontendOptions& options,
                      const StartPose& start,
                      const std::vector<LoopConstraint>& constraints,
                      const std::string& path);

// Ok when `path` is a whole recording (its end line present) for this
// dataset, frontend options, start pose and constraints; otherwise the
// refusal ReplayFrontend would give for its header (InvalidInput naming
// the file, line and field), or that it is truncated. Reads the header and
// the last line only: what sweep checks before trusting a recording.
Status CheckFrontendRecording(const Dataset& dataset,
                              const FrontendOptions& options,
                              const StartPose& start,
                              const std::vector<LoopConstraint>& constraints,
                              const std::string& path);

// Frontend::Run from a recording: refuses (InvalidInput naming the file,
// line and field) a file of another format, dataset or frontend, or a
// damaged one, before the first event when the header is at fault.
Status ReplayFrontend(const Dataset& dataset, const FrontendOptions& options,
                      const StartPose& start,
                      const std::vector<LoopConstraint>& constraints,
                      const std::string& path, const Frontend::Sink& sink,
                      FrontendSummary* summary);

}  // namespace auvslam

#endif  // AUVSLAM_FRONTEND_FRONTEND_RECORDING_H_
