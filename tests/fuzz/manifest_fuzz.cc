// Fuzz target: the dataset manifest (dataset.yaml, ReadManifest). An
// accepted manifest, written by ManifestToYaml and read again, gives the
// same text.
#include "datasets/manifest.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace auvslam;
  const std::string dir = fuzz::FreshDir("manifest");
  fuzz::WriteInput(dir, "dataset.yaml", data, size);
  Manifest m;
  const Status s = ReadManifest(dir, &m);
  fuzz::RequireNamesFile(s, dir + "/dataset.yaml");
  if (!s.ok()) return 0;
  const std::string yaml = ManifestToYaml(m);
  const std::string again = fuzz::FreshDir("manifest-again");
  fuzz::WriteText(again, "dataset.yaml", yaml);
  Manifest m2;
  const Status s2 = ReadManifest(again, &m2);
  fuzz::Require(s2.ok(), "the written manifest is refused: " + s2.message());
  fuzz::Require(ManifestToYaml(m2) == yaml,
                "the manifest changes when written and read again");
  return 0;
}
