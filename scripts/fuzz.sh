#!/usr/bin/env bash
# Runs every fuzz target (docs/fuzzing.md): the C++ libFuzzer targets (built with Clang, ASan
# and UBSan in build/fuzz) and the Atheris target of each Python loader.
#
#   scripts/fuzz.sh [SECONDS [TARGET...]]   each target (or those named) for SECONDS (default 60);
#                                           make fuzz FUZZ_SECONDS=...
#   scripts/fuzz.sh --smoke       from a fixed seed, C++ targets 30 s and Python loaders 15 s each (make test)
#
# The corpus grows in build/fuzz/corpus/<target> (the smoke run's in build/fuzz/smoke-corpus,
# emptied first) (seeded from fuzz/corpus and, for the BVH
# parser, the shipped clips); a crash, hang (10 s), memory blow-up (2 GB) or sanitizer report
# stops the run with the input saved as build/fuzz/crash-*; copy it into fuzz/crashes/<target>/
# with its fix, so that every test run replays it. The executions per target are appended to
# fuzz/runs.tsv (the smoke run's to build/fuzz/runs.tsv); scripts/fuzz_report.py sums them into
# fuzz/results.md.
set -euo pipefail
cd "$(dirname "$0")/.."

smoke=0
seconds=60
if [ "${1:-}" = "--smoke" ]; then smoke=1; else seconds=${1:-60}; fi
if ! [[ "$seconds" =~ ^[0-9]+$ ]]; then
  echo "fuzz: the first argument is the seconds per target (or --smoke), got '$seconds'" >&2
  exit 2
fi
shift || true
only=" $* "  # the targets to run (names as in fuzz/results.md); none: all

wanted() { [ "$only" = "  " ] || [[ "$only" == *" $1 "* ]]; }
out=build/fuzz
clangxx=${CLANGXX:-clang++-14}
py=.venv/bin/python
record=fuzz/runs.tsv
corpus=$out/corpus
if [ $smoke = 1 ]; then
  # The smoke run starts from the seeds alone, so that its fixed seed replays the same inputs.
  record=$out/runs.tsv
  corpus=$out/smoke-corpus
  rm -rf "$corpus"
fi

if [ ! -f $out/build.ninja ]; then
  cmake -S . -B $out -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="$clangxx" \
    -DMOTIONRECON_BUILD_FUZZERS=ON -DMOTIONRECON_BUILD_TESTS=OFF -DMOTIONRECON_BUILD_BENCHMARKS=OFF \
    -DMOTIONRECON_INSTALL=OFF >/dev/null
fi
cmake --build $out --target fuzz_bvh fuzz_solvers

limits=(-timeout=10 -rss_limit_mb=2048 -print_final_stats=1)
if [ $smoke = 1 ]; then
  # A fixed seed: the same mutations in the same order on every run (the time decides how far).
  budget=(-seed=1 -max_total_time=30)
  pybudget=(-seed=1 -max_total_time=15)
else
  budget=(-max_total_time="$seconds")
  pybudget=(-max_total_time="$seconds")
fi

run() {  # name, then the command; records the executions and the wall time
  local name=$1 log=$out/logs/$1.log start end
  shift
  wanted "$name" || return 0
  mkdir -p $out/logs "$corpus/$name"
  start=$(date +%s)
  if ! "$@" >"$log" 2>&1; then
    tail -n 40 "$log"
    echo "fuzz: $name found a problem; the input is in $out (crash-*, timeout-*, oom-*), the log in $log" >&2
    exit 1
  fi
  end=$(date +%s)
  local execs
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  printf '%s\t%s\t%s\t%s\n' "$(date -u +%FT%TZ)" "$name" "${execs:-0}" "$((end - start))" >>"$record"
  echo "fuzz: $name: ${execs:-0} executions in $((end - start)) s"
}

# Seeds for the BVH parser: the fixtures and the first 40 frames of each shipped clip (the
# clips themselves are left as they are).
mkdir -p $out/seeds/fuzz_bvh
cp fuzz/corpus/fuzz_bvh/* $out/seeds/fuzz_bvh/
$py - <<'EOF'
from pathlib import Path
for clip in Path("data/mocap").glob("*.bvh"):
    lines = clip.read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("Frame Time:"))
    head = ["Frames: 40" if line.startswith("Frames:") else line for line in lines[:i + 1]]
    Path("build/fuzz/seeds/fuzz_bvh", clip.name).write_text("\n".join(head + lines[i + 1:i + 41]) + "\n")
EOF

art=(-artifact_prefix=$out/)
run fuzz_bvh $out/fuzz/fuzz_bvh "${limits[@]}" "${budget[@]}" "${art[@]}" -max_len=65536 \
  "$corpus/fuzz_bvh" $out/seeds/fuzz_bvh
run fuzz_solvers $out/fuzz/fuzz_solvers "${limits[@]}" "${budget[@]}" "${art[@]}" \
  "$corpus/fuzz_solvers" fuzz/corpus/fuzz_solvers
if ! $py -c "import atheris" 2>/dev/null; then
  if $py -c "import sys; sys.exit(sys.version_info < (3, 12))"; then
    echo "fuzz: Atheris has no wheel for this Python (> 3.11): the Python targets are skipped" >&2
    exit 0
  fi
  echo "fuzz: Atheris is missing (scripts/setup.sh test installs requirements-fuzz.txt)" >&2
  exit 1
fi
loaders=$($py -c "import runpy; print(' '.join(runpy.run_path('fuzz/fuzz_loaders.py')['LOADERS']))")
[ -n "$loaders" ] || { echo "fuzz: fuzz/fuzz_loaders.py lists no loaders" >&2; exit 1; }
for loader in $loaders; do
  run "py_$loader" $py fuzz/fuzz_loaders.py "$loader" "${limits[@]}" "${pybudget[@]}" "${art[@]}" -max_len=65536 \
    "$corpus/py_$loader" "fuzz/corpus/python/$loader"
done
