#!/usr/bin/env python3
"""Writes Plaza1_.mat, a small MATLAB level-5 excerpt of the real CMU Plaza1
file (GT rows within the DR/TD excerpts' time span, and TL), with GT as a
compressed element and TL uncompressed, so both paths of the reader are
tested. Reads the full file from ../shared/datasets (run from the repo root:
python3 tests/data/import/plaza/make_excerpt.py)."""
import os, struct, zlib

SRC = "../shared/datasets/range-only-plaza-gtsam/Plaza1_.mat"
OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "Plaza1_.mat")


def read_matrices(path):
    d = open(path, "rb").read()
    off, out = 128, {}
    while off < len(d):
        t, n = struct.unpack("<II", d[off:off + 8])
        body = d[off + 8:off + 8 + n]
        off += 8 + (n if t == 15 else (n + 7) // 8 * 8)
        if t == 15:
            body = zlib.decompress(body)
            t, n = struct.unpack("<II", body[:8])
            body = body[8:8 + n]
        if t != 14:
            continue
        p = 0
        elems = []
        while p < len(body):
            tt, nn = struct.unpack("<II", body[p:p + 8])
            if tt >> 16:
                elems.append((tt & 0xffff, body[p + 4:p + 4 + (tt >> 16)]))
                p += 8
            else:
                elems.append((tt, body[p + 8:p + 8 + nn]))
                p += 8 + (nn + 7) // 8 * 8
        rows, cols = struct.unpack("<ii", elems[1][1][:8])
        name = elems[2][1].decode()
        if elems[3][0] != 9:
            continue
        vals = struct.unpack("<%dd" % (rows * cols), elems[3][1])
        out[name] = (rows, cols, vals)
    return out


def element(t, payload):
    pad = (8 - len(payload) % 8) % 8
    return struct.pack("<II", t, len(payload)) + payload + b"\0" * pad


def matrix(name, rows, cols, vals):
    body = element(6, struct.pack("<II", 6, 0))           # flags: double class
    body += element(5, struct.pack("<ii", rows, cols))     # dimensions
    body += element(1, name.encode())                      # name
    body += element(9, struct.pack("<%dd" % len(vals), *vals))
    return element(14, body)


m = read_matrices(SRC)
dr_t = [float(l.split()[0]) for l in open(os.path.join(os.path.dirname(OUT), "Plaza1_DR.txt"))]
rows, cols, v = m["GT"]
keep = [r for r in range(rows) if v[r] <= dr_t[-1] + 1.0]
gt = [v[c * rows + r] for c in range(cols) for r in keep]
header = b"MATLAB 5.0 MAT-file, auvslam test excerpt of Plaza1_.mat".ljust(116, b" ")
out = header + b"\0" * 8 + struct.pack("<H", 0x0100) + b"IM"
gt_el = matrix("GT", len(keep), cols, gt)
out += struct.pack("<II", 15, len(zlib.compress(gt_el))) + zlib.compress(gt_el)
tr, tc, tv = m["TL"]
out += matrix("TL", tr, tc, list(tv))
open(OUT, "wb").write(out)
print("wrote", OUT, len(keep), "GT rows")
