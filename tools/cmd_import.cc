// auvslam import --format FMT --in PATH --out DIR [--time-base index:HZ]
//                [--config FILE] [--quiet]
#include <cstdio>
#include <iostream>
#include <memory>

#include "datasets/importers/importers.h"
#include "tools/cli_common.h"
#include "tools/progress.h"

namespace auvslam {

RunFunction AddImportCommand(CLI::App* sub) {
  auto req = std::make_shared<ImportRequest>();
  sub->add_option("--format", req->format,
                  "stpere | goats | plaza | victoria | carmen | xtf | gsf")
      ->required()
      ->check(CLI::IsMember(ImportFormats()));
  sub->add_option("--in", req->in_path,
                  "Input: stpere: log folder or one of its .log files; goats: "
                  "factor_graph.pyfg;\n"
                  "plaza: path prefix (…/Plaza1); victoria: victoria_park.txt; "
                  "carmen: .log or .log.gz;\n"
                  "xtf: an .xtf file; gsf: a .gsf file")
      ->required();
  sub->add_option("--out", req->out_dir,
                  "Output dataset directory (written atomically)")
      ->required();
  sub->add_option("--reference", req->reference,
                  "carmen: 'flaser' makes the FLASER poses groundtruth.tum");
  sub->add_option("--odometry-noise", req->odometry_noise_seed,
                  "carmen (with --reference flaser): replace odometry by DR "
                  "from the reference motion with\n"
                  "seeded noise (scale, additive, heading drift; "
                  "datasets/importers/README.md)");
  sub->add_option("--heading", req->heading,
                  "stpere: heading source, dvl (default, compass) or mti")
      ->check(CLI::IsMember({"dvl", "mti"}));
  sub->add_option("--time-base", req->time_base,
                  "carmen: index:HZ puts FLASER record k at k / HZ s, for "
                  "logs whose timestamps do not\n"
                  "increase (printed with too few digits); the manifest "
                  "metadata says time_base: index:HZ");
  sub->add_option("--config", req->config,
                  "xtf, gsf: sonar mounting and navigation options (YAML; "
                  "datasets/importers/README.md)");
  const std::shared_ptr<bool> quiet = AddQuietFlag(sub);
  return [req, quiet]() {
    Progress progress("import " + req->format, *quiet);
    req->progress = [&](double f, const std::string& what) {
      progress.Update(f, what);
    };
    ImportSummary sum;
    const Status s = Import(*req, &sum);
    progress.Done();
    req->progress = nullptr;
    if (!s.ok()) return ReportStatus("import", s);
    for (const std::string& n : sum.notes)
      std::fprintf(stderr, "import: %s\n", n.c_str());
    std::cout << "imported " << req->format << " -> " << req->out_dir << "\n";
    for (const auto& [k, v] : sum.records)
      std::cout << "  " << k << ": " << v << "\n";
    return 0;
  };
}

}  // namespace auvslam
