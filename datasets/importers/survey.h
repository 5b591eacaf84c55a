// What the sonar-file importers (xtf, gsf) share: the sonar mounting config,
// the navigation and attitude samples they decode, and the writing of those
// into dataset streams in the local UTM frame (datasets/importers/README.md).
#ifndef AUVSLAM_DATASETS_IMPORTERS_SURVEY_H_
#define AUVSLAM_DATASETS_IMPORTERS_SURVEY_H_

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

#include "datasets/config_binder.h"
#include "datasets/dataset.h"
#include "datasets/importers/importers.h"
#include "datasets/importers/utm.h"

namespace auvslam {

inline constexpr double kRadPerDeg = M_PI / 180.0;

// `import --format xtf|gsf --config FILE`: where the sonar sits and how
// the navigation-derived velocity is formed. Every key is optional.
struct SurveyImportOptions {
  // The multibeam head in the body frame (x forward, y starboard, z down), m.
  Eigen::Vector3d multibeam_lever_arm_m = Eigen::Vector3d::Zero();
  // The sonar frame in the body frame, ZYX Euler (roll, pitch, yaw), deg;
  // 0: the head looks straight down, across-track angles to starboard.
  Eigen::Vector3d multibeam_rpy_deg = Eigen::Vector3d::Zero();
  // The velocity over ground at a navigation sample is the central
  // difference of the positions about half this span before and after, s.
  double velocity_span_s = 1.0;
  // Standard deviation written with that velocity, per axis, m/s.
  double velocity_std_mps = 0.05;
  // Standard deviation of roll and pitch / of heading written with the
  // attitude, deg.
  double attitude_std_deg = 0.1;
  double heading_std_deg = 0.5;

  template <class B>
  void Bind(B& b) {
    b.Section("multibeam", [&] {
      b.Field("lever_arm_m", &multibeam_lever_arm_m);
      b.Field("rpy_deg", &multibeam_rpy_deg);
    });
    b.Field("velocity_span_s", &velocity_span_s);
    b.Check(velocity_span_s > 0 && velocity_span_s <= 60, "velocity_span_s",
            "must be in (0, 60]");
    b.Field("velocity_std_mps", &velocity_std_mps);
    b.Check(velocity_std_mps > 0, "velocity_std_mps", "must be > 0");
    b.Field("attitude_std_deg", &attitude_std_deg);
    b.Check(attitude_std_deg > 0, "attitude_std_deg", "must be > 0");
    b.Field("heading_std_deg", &heading_std_deg);
    b.Check(heading_std_deg > 0, "heading_std_deg", "must be > 0");
  }
};

// A position of the vehicle (or vessel reference point) from the file.
struct SurveyFix {
  double t_s = 0;  // Unix time
  double lat_deg = 0, lon_deg = 0;
  double depth_m = 0;  // 0 for a surface vessel
  long record = 0;     // 1-based record number in the file, for messages
};

// An attitude sample: ZYX Euler angles (roll, pitch, heading) in radians.
struct SurveyAttitude {
  double t_s = 0;
  double roll_rad = 0, pitch_rad = 0, yaw_rad = 0;
  long record = 0;
};

// The decoded navigation of one file, in file order.
struct SurveyNavigation {
  std::vector<SurveyFix> fixes;
  std::vector<SurveyAttitude> attitude;
  bool has_depth = false;  // fixes carry a measured depth (depth stream)
};

// The local frame of the survey: the grid of its first fix, in which every
// fix must be expressible (an error names the first that is not, by its
// record number in `path`).
Status SurveyFrame(const std::string& path, const SurveyNavigation& nav,
                   UtmLocalFrame* frame);

// Checks a latitude/longitude pair; false with *status naming the record.
bool CheckLatLon(double lat_deg, double lon_deg, const std::string& where,
                 Status* status);

// Reads `request.config` (empty: defaults) strictly.
Status LoadSurveyOptions(const ImportRequest& request,
                         SurveyImportOptions* options);

// The manifest of a survey import: groundtruth, attitude, dvl (the
// navigation-derived velocity), depth when measured, multibeam when
// `multibeam` (with the configured mount), and the local frame's origin.
Manifest SurveyManifest(const std::string& format, const std::string& source,
                        const SurveyImportOptions& options,
                        const UtmLocalFrame& frame, bool has_depth,
                        bool multibeam);

// Drops the fixes and attitude samples whose time does not increase
// (counted in the summary), in file order.
void KeepIncreasingTimes(SurveyNavigation* nav, ImportSummary* summary);

// Writes groundtruth.tum (the fixes in the local frame with the attitude
// nearest in time), the attitude stream, the depth stream when measured and
// the dvl stream: the body-frame velocity over ground from the fixes.
Status WriteSurveyNavigation(const SurveyNavigation& nav,
                             const UtmLocalFrame& frame,
                             const SurveyImportOptions& options,
                             DatasetWriter* writer, ImportSummary* summary);

// The horizontal length of the fixes' track in the local frame, m.
double TrackLengthM(const SurveyNavigation& nav, const UtmLocalFrame& frame);

// Adds the survey's figures to the manifest metadata: `duration_s` (first
// to last fix) and `track_length_m`.
void AddSurveyFigures(const SurveyNavigation& nav, const UtmLocalFrame& frame,
                      Manifest* manifest);

// Writes the pings whose time increases (the others are dropped and
// counted) and their counts: multibeam, multibeam_beams,
// multibeam_dropped_repeated_time.
Status WriteMultibeam(const std::vector<MultibeamPing>& pings,
                      DatasetWriter* writer, ImportSummary* summary);

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_IMPORTERS_SURVEY_H_
