#!/usr/bin/env bash
# Runs every libFuzzer target of a build made with -DAUVSLAM_FUZZ=ON for a
# bounded time each, two at a time, and prints one line per target:
# seconds, executions, executions per second, corpus size, result.
#
#   bash scripts/fuzz.sh BUILD_DIR [SECONDS_PER_TARGET (30)] [TARGET...]
#
# Each target starts from its corpus in tests/fuzz/corpus/NAME; inputs it
# finds go to a scratch copy, never into the repository. A crash, a leak, a
# sanitizer report, a timeout (10 s per input) or running past 2 GB makes
# the script exit 1 and print the saved input: fix the reader, then keep
# the input as tests/fuzz/corpus/NAME/regression-WHAT (ctest replays it).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:?usage: scripts/fuzz.sh BUILD_DIR [SECONDS] [TARGET...]}
seconds=${2:-30}
shift $(( $# >= 2 ? 2 : 1 ))
if [ $# -gt 0 ]; then
  targets=("$@")
else
  targets=()
  for f in "$build"/fuzz/fuzz_*; do targets+=("$(basename "$f" | sed 's/^fuzz_//')"); done
fi
[ ${#targets[@]} -gt 0 ] || { echo "fuzz.sh: no fuzz targets in $build/fuzz" >&2; exit 2; }
work=$(mktemp -d "${TMPDIR:-/tmp}/auvslam-fuzz.XXXXXX")
trap 'rm -rf "$work"' EXIT

run_one() {  # NAME: fuzzes it, writes $work/NAME.line
  local name=$1 bin="$build/fuzz/fuzz_$1"
  mkdir -p "$work/$name/corpus" "$work/$name/tmp"
  local result=ok
  if ! TMPDIR="$work/$name/tmp" "$bin" -max_total_time="$seconds" -timeout=10 \
      -rss_limit_mb=2048 -print_final_stats=1 \
      -artifact_prefix="$work/$name/" \
      "$work/$name/corpus" "tests/fuzz/corpus/$name" >"$work/$name/log" 2>&1; then
    result="FAILED"
  fi
  local execs rate
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/$name/log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$work/$name/log" | tail -1)
  local corpus
  corpus=$(( $(ls "$work/$name/corpus" | wc -l) + $(ls "tests/fuzz/corpus/$name" | wc -l) ))
  printf '%-20s %8s %12s %10s %8s  %s\n' "$name" "$seconds" "${execs:-?}" \
      "${rate:-?}" "$corpus" "$result" >"$work/$name.line"
  if [ "$result" != ok ]; then
    { echo "---- fuzz_$name:"; grep -E "ERROR|fuzz property|SUMMARY|Test unit written|runtime error" \
        "$work/$name/log" | head -20
      for a in "$work/$name"/crash-* "$work/$name"/leak-* "$work/$name"/timeout-* "$work/$name"/oom-*; do
        [ -e "$a" ] && { mkdir -p out/fuzz-findings; cp "$a" "out/fuzz-findings/$name-$(basename "$a")";
                         echo "input saved as out/fuzz-findings/$name-$(basename "$a")"; }
      done; } >>"$work/$name.line"
  fi
  return 0
}
export -f run_one
export build seconds work

echo "fuzzing ${#targets[@]} targets for ${seconds} s each (two at a time)"
printf '%s\n' "${targets[@]}" | xargs -P 2 -I{} bash -c 'run_one {}' || true
printf '%-20s %8s %12s %10s %8s  %s\n' target seconds executions exec/s corpus result
status=0
for t in "${targets[@]}"; do
  cat "$work/$t.line"
  grep -q "FAILED" "$work/$t.line" && status=1
done
exit $status
