// Importers of real logs into dataset format v1 (`auvslam import`), all
// writing through DatasetWriter with groundtruth.tum where a reference
// exists. Each rejects a malformed line with file:line and field.
//
//   stpere    Girona abandoned-marina Ictineu logs: DVL, MTi, DGPS (reference)
//   goats     GOATS 2002 LBL (PyFG text): odometry, ranges to 4 beacons,
//   reference poses plaza     CMU Plaza range-only: DR, ranges, ground truth
//   and beacons from the .mat victoria  Victoria Park (iSAM text): odometry and
//   landmark observations carmen    CARMEN laser logs (plain or gzip): FLASER
//   scans, odometry, FLASER poses
//   xtf       XTF sonar files: positions, attitude, R2Sonic multibeam pings,
//             sidescan pings' navigation (xtf.cc)
//   gsf       GSF swath bathymetry: pings, attitude, navigation (gsf.cc)
#ifndef AUVSLAM_DATASETS_IMPORTERS_IMPORTERS_H_
#define AUVSLAM_DATASETS_IMPORTERS_IMPORTERS_H_

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "datasets/status.h"

namespace auvslam {

struct ImportRequest {
  std::string format;
  std::string in_path;
  std::string out_dir;
  // carmen: "flaser" makes the FLASER poses the ground truth.
  std::string reference;
  // carmen: >= 0 replaces the odometry by DR integrated from the reference
  // motion with seeded noise (docs in datasets/importers/README.md).
  int64_t odometry_noise_seed = -1;
  // stpere: heading source, "dvl" (default, the compass) or "mti".
  std::string heading = "dvl";
  // carmen: empty (the FLASER ipc_timestamp) or "index:HZ": FLASER record k
  // (from 0) at k / HZ seconds, for logs whose timestamps do not increase.
  std::string time_base;
  // xtf, gsf: the sonar mounting config (SurveyImportOptions in
  // datasets/importers/survey.h); empty: the defaults.
  std::string config;
  // Called with the fraction of the input read and what is being read;
  // empty: no progress (importers of large logs call it).
  std::function<void(double fraction, const std::string& what)> progress;
};

struct ImportSummary {
  std::map<std::string, long> records;
  // What the importer decided that the user should hear (one line each).
  std::vector<std::string> notes;
};

const std::vector<std::string>& ImportFormats();
Status Import(const ImportRequest& request, ImportSummary* summary);

// The individual importers.
Status ImportGoats(const ImportRequest& r, ImportSummary* s);
Status ImportVictoria(const ImportRequest& r, ImportSummary* s);
Status ImportCarmen(const ImportRequest& r, ImportSummary* s);
Status ImportPlaza(const ImportRequest& r, ImportSummary* s);
Status ImportStPere(const ImportRequest& r, ImportSummary* s);
Status ImportXtf(const ImportRequest& r, ImportSummary* s);
Status ImportGsf(const ImportRequest& r, ImportSummary* s);

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_IMPORTERS_IMPORTERS_H_
