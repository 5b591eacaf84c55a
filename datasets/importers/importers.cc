#include "datasets/importers/importers.h"

namespace auvslam {

const std::vector<std::string>& ImportFormats() {
  static const std::vector<std::string> kFormats = {
      "stpere", "goats", "plaza", "victoria", "carmen", "xtf", "gsf"};
  return kFormats;
}

Status Import(const ImportRequest& r, ImportSummary* s) {
  if (r.format == "goats") return ImportGoats(r, s);
  if (r.format == "victoria") return ImportVictoria(r, s);
  if (r.format == "carmen") return ImportCarmen(r, s);
  if (r.format == "plaza") return ImportPlaza(r, s);
  if (r.format == "stpere") return ImportStPere(r, s);
  if (r.format == "xtf") return ImportXtf(r, s);
  if (r.format == "gsf") return ImportGsf(r, s);
  return Status::InvalidInput(
      "unknown import format '" + r.format +
      "' (expected stpere, goats, plaza, victoria, carmen, xtf, gsf)");
}

}  // namespace auvslam
