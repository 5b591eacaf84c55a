// Fuzz target of one importer (`auvslam import --format F`), F given by
// AUVSLAM_FUZZ_FORMAT at build time. Single-file logs (goats, victoria,
// carmen plain or gzip, xtf, gsf) are the fuzzer's bytes; for the multi-file
// logs the first byte picks the file that is fuzzed (plaza: _.mat, _DR.txt,
// _TD.txt; stpere: _DVL.log, _MTI.log, _DGPS.log) and the others are the real
// excerpts of tests/data/import. carmen's first byte picks the options:
// none, --reference flaser, or that with --odometry-noise 7. Oracle: a refused
// log's message names its input; an accepted one has been written as a dataset
// that `auvslam validate` accepts.
#include <map>
#include <string>
#include <vector>

#include "datasets/dataset.h"
#include "datasets/importers/importers.h"
#include "tests/fuzz/fuzz_input.h"

namespace {

using namespace auvslam;

const std::string kFormat = AUVSLAM_FUZZ_FORMAT;
const std::string kExcerpts =
    std::string(AUVSLAM_SOURCE_DIR) + "/tests/data/import/";

struct Layout {
  std::vector<std::string> files;  // the log's files; one fuzzed, others real
  std::string excerpt_dir;         // where the real ones are
  std::string in_name;             // in_path relative to the input directory
};

Layout LayoutOf(const std::string& format) {
  if (format == "plaza")
    return {{"Plaza1_.mat", "Plaza1_DR.txt", "Plaza1_TD.txt"},
            kExcerpts + "plaza/",
            "Plaza1"};
  if (format == "stpere")
    return {{"_040825_1735_DVL.log", "_040825_1735_MTI.log",
             "_040825_1735_DGPS.log"},
            kExcerpts + "stpere/",
            "."};
  if (format == "carmen-gzip") return {{"log.gz"}, "", "log.gz"};
  return {{"log.txt"}, "", "log.txt"};
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const Layout layout = LayoutOf(kFormat);
  static std::map<std::string, std::string> real;  // excerpts, read once
  const bool carmen = kFormat.rfind("carmen", 0) == 0;
  int choice = 0;
  const int variants = layout.files.size() > 1 ? layout.files.size()
                       : carmen                ? 3
                                               : 1;
  if (variants > 1 && !fuzz::SplitSelector(&data, &size, variants, &choice))
    return 0;
  const std::string in_dir = fuzz::FreshDir("import-in");
  for (size_t k = 0; k < layout.files.size(); ++k) {
    const std::string& f = layout.files[k];
    if (layout.files.size() > 1 && static_cast<int>(k) != choice) {
      if (!real.count(f)) real[f] = fuzz::ReadWhole(layout.excerpt_dir + f);
      fuzz::WriteText(in_dir, f, real[f]);
    } else {
      fuzz::WriteInput(in_dir, f, data, size);
    }
  }
  ImportRequest r;
  r.format = carmen ? "carmen" : kFormat;
  r.in_path = in_dir + "/" + layout.in_name;
  r.out_dir = fuzz::ScratchDir() + "/import-out";
  fuzz::FreshDir("import-out");
  std::filesystem::remove_all(r.out_dir);
  if (carmen && choice >= 1) r.reference = "flaser";
  if (carmen && choice == 2) r.odometry_noise_seed = 7;
  ImportSummary summary;
  const Status s = Import(r, &summary);
  if (!s.ok()) {
    fuzz::Require(s.message().find("import-in") != std::string::npos,
                  "the error does not name the input: " + s.message());
    return 0;
  }
  std::vector<StreamSummary> streams;
  const Status v = ValidateDataset(r.out_dir, &streams);
  fuzz::Require(v.ok(), "the imported dataset is invalid: " + v.message());
  return 0;
}
