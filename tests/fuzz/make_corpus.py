#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets (tests/fuzz/corpus/NAME/seed-*)
from the repository's real excerpts and bundled files: short cuts of each log,
so that a fuzzer starts from inputs that reach deep into the readers.
Regression inputs (corpus/NAME/regression-*) are not touched.

    python3 tests/fuzz/make_corpus.py [AUVSLAM_BINARY]

The binary (default build/auvslam) makes the loop-closure constraints seed
(harbor-fls, seed 1). The xtf and gsf seeds are cut from the sample files of
$AUVSLAM_DATASETS (default ../shared/datasets)/multibeam-sidescan-formats;
without them the committed seeds of those targets are kept.
Selector bytes follow the targets: stream = the StreamKind index, scenario =
the index in ScenarioNames(), plaza/stpere = the fuzzed file, carmen = the
option set, posegraph = --allow-gaps.
"""
import glob, os, shutil, struct, subprocess, sys, tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUT = os.path.join(ROOT, "tests", "fuzz", "corpus")
SAMPLE = os.path.join(ROOT, "datasets", "samples", "mini-survey")
IMPORT = os.path.join(ROOT, "tests", "data", "import")
STREAMS = ["groundtruth", "attitude", "depth", "dvl", "odometry2d", "gps", "usbl",
           "lbl", "landmarks", "multibeam", "fls", "scan2d", "ice_truth"]
SCENARIOS = ["bathy-survey", "harbor-fls", "iceberg", "tag-survey", "butts-survey"]


def read(path):
    with open(path, "rb") as f:
        return f.read()


def head_lines(data, n):
    return b"".join(data.splitlines(keepends=True)[:n])


def put(target, name, data, selector=None):
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    if selector is not None:
        data = bytes([selector]) + data
    with open(os.path.join(d, "seed-" + name), "wb") as f:
        f.write(data)


def binary_records(data, kind, n):
    """The 16-byte header and the first n records of a binary stream."""
    pos = 16
    for _ in range(n):
        if pos >= len(data):
            break
        if kind == "multibeam":
            beams = struct.unpack_from("<I", data, pos + 8)[0]
            pos += 12 + 16 * beams
        elif kind == "fls":
            beams, bins = struct.unpack_from("<II", data, pos + 16)
            pos += 24 + 8 * beams + beams * bins
        else:  # scan2d
            count = struct.unpack_from("<I", data, pos + 20)[0]
            pos += 24 + 4 * count
    return data[:pos]


def dataset_seeds():
    for d in [SAMPLE] + sorted(glob.glob(os.path.join(ROOT, "tests/data/bad/*/"))):
        y = os.path.join(d, "dataset.yaml")
        if os.path.exists(y):
            put("manifest", os.path.basename(os.path.normpath(d)) + ".yaml", read(y))
    for k, kind in enumerate(STREAMS):
        for f in glob.glob(os.path.join(SAMPLE, kind + ".*")):
            data = read(f)
            cut = binary_records(data, kind, 2) if f.endswith(".bin") else head_lines(data, 12)
            put("stream", kind, cut, k)
    gt = read(os.path.join(SAMPLE, "groundtruth.tum"))
    put("tum", "groundtruth.tum", head_lines(gt, 20))
    put("esri_grid", "tiny.asc", read(os.path.join(ROOT, "tests/data/terrain/tiny.asc")))
    put("mat5", "plaza.mat", read(os.path.join(IMPORT, "plaza/Plaza1_.mat")))


def config_seeds():
    for f in sorted(glob.glob(os.path.join(ROOT, "datasets/sim/configs/*.yaml"))):
        name = os.path.basename(f)[:-5]
        scenario = next((k for k, s in enumerate(SCENARIOS) if name.startswith(s)), 0)
        put("scenario", name + ".yaml", read(f), scenario)
    for f in sorted(glob.glob(os.path.join(ROOT, "tools/configs/*.yaml"))):
        put("run_config", os.path.basename(f), read(f))
    put("sweep", "scenario.yaml",
        b"scenario: bathy-survey\ndataset_seeds: [1, 2]\nbackends: [dr, posegraph]\n"
        b"seeds: [1, 2]\nparameters:\n  backends.posegraph.robust_kernel: [huber, cauchy]\n")


def graph_seeds():
    put("posegraph", "tinyGrid3D.g2o",
        head_lines(read(os.path.join(ROOT, "tests/data/posegraph/tinyGrid3D.g2o")), 40), 0)
    put("posegraph", "w100.graph",
        head_lines(read(os.path.join(ROOT, "tests/data/posegraph/w100.graph")), 40), 1)


def importer_seeds(binary):
    put("import_goats", "pyfg", head_lines(read(os.path.join(IMPORT, "goats/factor_graph.pyfg")), 40))
    put("import_victoria", "txt", head_lines(read(os.path.join(IMPORT, "victoria/victoria_park.txt")), 40))
    log = read(os.path.join(IMPORT, "carmen/intel-excerpt.log"))
    cut = head_lines(log, 14)
    for option in range(3):
        put("import_carmen", "intel-%d" % option, cut, option)
    import gzip
    put("import_carmen_gzip", "intel.gz", gzip.compress(cut, mtime=0), 0)
    for k, f in enumerate(["Plaza1_.mat", "Plaza1_DR.txt", "Plaza1_TD.txt"]):
        data = read(os.path.join(IMPORT, "plaza", f))
        put("import_plaza", f, data if f.endswith(".mat") else head_lines(data, 40), k)
    for k, f in enumerate(["_040825_1735_DVL.log", "_040825_1735_MTI.log", "_040825_1735_DGPS.log"]):
        put("import_stpere", f, head_lines(read(os.path.join(IMPORT, "stpere", f)), 40), k)
    with tempfile.TemporaryDirectory() as tmp:
        quiet = dict(check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        harbor = os.path.join(tmp, "harbor")
        subprocess.run([binary, "simulate", "--scenario", "harbor-fls", "--seed", "1",
                        "--out", harbor], **quiet)
        subprocess.run([binary, "constraints", "--dataset", harbor, "--out",
                        os.path.join(tmp, "c.csv")], **quiet)
        put("constraints", "harbor-fls.csv", head_lines(read(os.path.join(tmp, "c.csv")), 4))


SONAR = os.path.join(os.environ.get("AUVSLAM_DATASETS",
                                    os.path.join(ROOT, "..", "shared", "datasets")),
                     "multibeam-sidescan-formats")
SONAR_TARGETS = ["import_xtf", "import_gsf"]


def xtf_packets(data, n):
    """The 1024-byte file header and the first n packets of an XTF file."""
    pos = 1024
    for _ in range(n):
        pos += struct.unpack_from("<I", data, pos + 10)[0]
    return data[:pos]


def gsf_records(data, n):
    """The first n records of a GSF file."""
    pos = 0
    for _ in range(n):
        size, word = struct.unpack_from(">II", data, pos)
        pos += (12 if word & 0x80000000 else 8) + size
    return data[:pos]


def sonar_seeds():
    """A position, an attitude and an R2Sonic packet; three sidescan pings; the
    GSF header to the first ping and attitude record."""
    put("import_xtf", "r2sonic.xtf",
        xtf_packets(read(os.path.join(SONAR, "r2sonic2026_sfbay_150708_0001.xtf")), 3))
    put("import_xtf", "sidescan.xtf",
        xtf_packets(read(os.path.join(SONAR, "iver2_seascan_sidescan_scotsman.xtf")), 3))
    put("import_gsf", "em302.gsf",
        gsf_records(read(os.path.join(SONAR, "em302_ex1604_gsf3_08.gsf")), 8))


def main():
    binary = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "build", "auvslam")
    have_sonar = os.path.isdir(SONAR)
    for f in glob.glob(os.path.join(OUT, "*", "seed-*")):
        if have_sonar or os.path.basename(os.path.dirname(f)) not in SONAR_TARGETS:
            os.remove(f)
    dataset_seeds()
    config_seeds()
    graph_seeds()
    importer_seeds(binary)
    if have_sonar:
        sonar_seeds()


if __name__ == "__main__":
    main()
