#!/usr/bin/env bash
# The sanitizer pass of the test command: builds auvslam with clang,
# AddressSanitizer, UndefinedBehaviorSanitizer and libFuzzer's coverage
# instrumentation (-DAUVSLAM_SANITIZE=ON -DAUVSLAM_FUZZ=ON) in BUILD_DIR,
# runs the whole test suite there (any sanitizer report fails its test),
# then every fuzz target for SECONDS each.
#
#   bash scripts/sanitize.sh [BUILD_DIR (build-sanitize)] [SECONDS (20)]
#
# Needs clang-14, libfuzzer-14-dev and libclang-rt-14-dev
# (scripts/install-deps.sh installs them).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-sanitize}
seconds=${2:-20}
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
CC=clang-14 CXX=clang++-14 cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release \
  -DAUVSLAM_SANITIZE=ON -DAUVSLAM_FUZZ=ON
cmake --build "$build" -j2
ctest --test-dir "$build" --output-on-failure -j2
bash scripts/fuzz.sh "$build" "$seconds"
