#!/usr/bin/env bash
# The installed package: `cmake --install` the build into a scratch prefix,
# build examples/out_of_tree_backend against it (find_package(auvslam)),
# and run its `fix-reset` backend on the bundled sample survey; the run must
# list the backend, write a trajectory and use the sample's fixes.
# Usage: out_of_tree_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1 src=$2
tmp=$(mktemp -d "${TMPDIR:-/tmp}/auvslam_install.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" > "$tmp/install.log"
cache() { grep "^$1:" "$build/CMakeCache.txt" | cut -d= -f2-; }
extra=()
command -v ccache > /dev/null && extra+=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
# A sanitized (or fuzzing) build's libraries need the same runtime at link.
flags=""
[ "$(cache AUVSLAM_SANITIZE)" = ON ] && flags="-fsanitize=address,undefined"
[ "$(cache AUVSLAM_FUZZ)" = ON ] && flags="$flags -fsanitize=fuzzer-no-link"
[ -n "$flags" ] && extra+=(-DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="$flags")
cmake -S "$src/examples/out_of_tree_backend" -B "$tmp/example" \
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$tmp/prefix" \
  -DCMAKE_CXX_COMPILER="$(cache CMAKE_CXX_COMPILER)" \
  "${extra[@]}" > "$tmp/configure.log" ||
  { cat "$tmp/configure.log"; exit 1; }
cmake --build "$tmp/example" > "$tmp/build.log" 2>&1 || { tail -40 "$tmp/build.log"; exit 1; }
program=$tmp/example/auvslam_example
"$program" run --help | grep -q "fix-reset" ||
  { echo "fix-reset is not among the backends of run --help"; exit 1; }
"$program" run --quiet --dataset "$src/datasets/samples/mini-survey" \
  --backend fix-reset --out "$tmp/run" > /dev/null
poses=$(grep -vc '^#' "$tmp/run/trajectory.tum")
[ "$poses" -gt 10 ] || { echo "trajectory.tum has $poses poses"; exit 1; }
grep -q '"fixes_used": [1-9]' "$tmp/run/metrics.json" ||
  { echo "metrics.json does not count any fix used:"; cat "$tmp/run/metrics.json"; exit 1; }
echo "out-of-tree backend: $poses poses"
