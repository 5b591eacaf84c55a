#!/usr/bin/env python3
"""Writes the bad-input table of tests/data/bad/: one small dataset per rule of
dataset format v1, each with exactly one defect, plus cases.tsv listing the
file, line (or record) and field the error message must name.
The generated folders are committed; re-run this after changing a case."""
import os
import shutil
import struct

HERE = os.path.dirname(os.path.abspath(__file__))

MANIFEST = """format: auvslam-dataset
format_version: 1
name: bad-{name}
frames:
  world: ned
units:
  length: m
  angle: rad
  time: s
streams:
  groundtruth:
    file: groundtruth.tum
  depth:
    file: depth.csv
  dvl:
    file: dvl.csv
  lbl:
    file: lbl.csv
  multibeam:
    file: multibeam.bin
beacons:
  - id: 1
    position_m: [0, 0, 30]
"""

GT = ["# t x y z qx qy qz qw",
      "0 0 0 10 0 0 0 1",
      "1 1 0 10 0 0 0 1",
      "2 2 0 10 0 0 0 1"]
DEPTH = ["t_s,depth_m,std_m", "0.5,10.01,0.05", "1.5,9.98,0.05", "2.5,10.02,0.05"]
DVL = ["t_s,vx_mps,vy_mps,vz_mps,std_vx_mps,std_vy_mps,std_vz_mps,valid",
       "0,1,0,0,0.005,0.005,0.005,1",
       "0.2,1,0,0,0.005,0.005,0.005,1",
       "0.4,1,0,0,0.005,0.005,0.005,1",
       "0.6,1,0,0,0.005,0.005,0.005,0"]
LBL = ["t_s,beacon_id,range_m,std_m", "1,1,20.5,0.75", "2,1,20.9,0.75"]


def multibeam(pings, nan_at=None):
    out = b"AUVSLMB1" + struct.pack("<II", 1, 0)
    for k in range(pings):
        out += struct.pack("<dI", float(k), 4)
        for i in range(4):
            r = float("nan") if nan_at == (k, i) else 20.0 + i
            out += struct.pack("<ffff", r, -0.5 + i / 3.0, 0.0, 1.0)
    return out


def write_case(name, edit):
    d = os.path.join(HERE, name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    files = {
        "dataset.yaml": MANIFEST.format(name=name),
        "groundtruth.tum": "\n".join(GT) + "\n",
        "depth.csv": "\n".join(DEPTH) + "\n",
        "dvl.csv": "\n".join(DVL) + "\n",
        "lbl.csv": "\n".join(LBL) + "\n",
        "multibeam.bin": multibeam(3),
    }
    edit(files)
    for fname, content in files.items():
        if content is None:
            continue
        mode = "wb" if isinstance(content, bytes) else "w"
        with open(os.path.join(d, fname), mode) as f:
            f.write(content)


def replace_line(files, fname, line_no, text):
    lines = files[fname].split("\n")
    lines[line_no - 1] = text
    files[fname] = "\n".join(lines)


CASES = []


def case(name, file, where, field, edit):
    CASES.append((name, file, where, field))
    write_case(name, edit)


def main():
    write_case("good", lambda f: None)
    case("missing_column", "dvl.csv", "1", "vz_mps",
         lambda f: f.update({"dvl.csv": "\n".join(
             [",".join(c for c in l.split(",") if c != "vz_mps") if i == 0 else
              ",".join(l.split(",")[:3] + l.split(",")[4:]) for i, l in enumerate(DVL)]) + "\n"}))
    case("unknown_column", "depth.csv", "1", "temperature_c",
         lambda f: f.update({"depth.csv": "\n".join(
             [DEPTH[0] + ",temperature_c"] + [l + ",12.5" for l in DEPTH[1:]]) + "\n"}))
    case("non_numeric", "dvl.csv", "4", "vx_mps",
         lambda f: replace_line(f, "dvl.csv", 4, "0.4,1.2.3,0,0,0.005,0.005,0.005,1"))
    case("nan_value", "depth.csv", "3", "depth_m",
         lambda f: replace_line(f, "depth.csv", 3, "1.5,nan,0.05"))
    case("inf_value", "groundtruth.tum", "3", "z",
         lambda f: replace_line(f, "groundtruth.tum", 3, "1 1 0 inf 0 0 0 1"))
    case("time_not_increasing", "dvl.csv", "5", "t_s",
         lambda f: replace_line(f, "dvl.csv", 5, "0.4,1,0,0,0.005,0.005,0.005,0"))
    case("time_decreasing_tum", "groundtruth.tum", "4", "t",
         lambda f: replace_line(f, "groundtruth.tum", 4, "0.5 2 0 10 0 0 0 1"))
    case("wrong_field_count", "dvl.csv", "3", "",
         lambda f: replace_line(f, "dvl.csv", 3, "0.2,1,0,0,0.005,0.005,1"))
    case("missing_stream_file", "dataset.yaml", "13", "streams.depth",
         lambda f: f.update({"depth.csv": None}))
    case("truncated_binary", "multibeam.bin", "record 3", "beams",
         lambda f: f.update({"multibeam.bin": multibeam(3)[:-7]}))
    case("nan_in_binary", "multibeam.bin", "record 2", "range_m",
         lambda f: f.update({"multibeam.bin": multibeam(3, nan_at=(1, 2))}))
    case("unknown_manifest_key", "dataset.yaml", "17", "streams.dvl.rate_hz",
         lambda f: f.update({"dataset.yaml": f["dataset.yaml"].replace(
             "    file: dvl.csv\n", "    file: dvl.csv\n    rate_hz: 5\n")}))
    case("unknown_stream", "dataset.yaml", "21", "streams.sidescan",
         lambda f: f.update({"dataset.yaml": f["dataset.yaml"].replace(
             "beacons:", "  sidescan:\n    file: sidescan.bin\nbeacons:")}))
    case("bad_format_version", "dataset.yaml", "2", "format_version",
         lambda f: f.update({"dataset.yaml": f["dataset.yaml"].replace(
             "format_version: 1", "format_version: 7")}))
    case("unknown_beacon", "lbl.csv", "3", "beacon_id",
         lambda f: replace_line(f, "lbl.csv", 3, "2,7,20.9,0.75"))
    case("bad_quaternion", "groundtruth.tum", "2", "qw",
         lambda f: replace_line(f, "groundtruth.tum", 2, "0 0 0 10 0 0 0 2"))
    case("negative_std", "depth.csv", "2", "std_m",
         lambda f: replace_line(f, "depth.csv", 2, "0.5,10.01,-0.05"))
    case("non_si_units", "dataset.yaml", "7", "units.length",
         lambda f: f.update({"dataset.yaml": f["dataset.yaml"].replace(
             "length: m", "length: ft")}))
    with open(os.path.join(HERE, "cases.tsv"), "w") as f:
        f.write("case\tfile\tline_or_record\tfield\n")
        for c in CASES:
            f.write("\t".join(c) + "\n")


if __name__ == "__main__":
    main()
