#!/usr/bin/env bash
# Coverage-guided fuzzing of the readers and the env step with libFuzzer (the targets in fuzz/).
#
#   bash scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]     (default 30 s; targets bvh npz npy pickle env_step)
#
# Builds the targets with the coverage instrumentation cargo-fuzz uses (`cargo fuzz build -s none`), on the
# stable toolchain, in target/fuzz, then runs each for the given time from its seeds (fuzz/corpus/TARGET) and
# the cases found before (fuzz/regressions/TARGET). Prints runs, inputs per second and crashes per target and
# exits 1 if any target crashed; a crashing input is written to fuzz/artifacts/TARGET/ (copy it into
# fuzz/regressions/TARGET/ once fixed: `cargo test -p ringside-fuzz` runs every regression case).
# FUZZ_SEED=N fixes libFuzzer's random seed: the run is then the same sequence of inputs every time, so a run
# of S seconds is a prefix of a longer run with the same seed (CI uses this: its result does not depend on
# luck). Without it each run explores anew.
# With cargo-fuzz and a nightly toolchain, `cargo +nightly fuzz run TARGET` runs the same targets.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${1:-30}
shift || true
if [ "$#" -gt 0 ]; then targets=("$@"); else targets=(bvh npz npy pickle env_step); fi

triple=$(rustc -vV | sed -n 's/^host: //p')
flags=(
  --cfg fuzzing
  -Cpasses=sancov-module
  -Cllvm-args=-sanitizer-coverage-level=4
  -Cllvm-args=-sanitizer-coverage-inline-8bit-counters
  -Cllvm-args=-sanitizer-coverage-pc-table
  -Cllvm-args=-sanitizer-coverage-trace-compares
  -Cdebug-assertions
  -Coverflow-checks
)
echo "fuzz: building the targets (instrumented, target/fuzz)"
# --target keeps the instrumentation off build scripts and proc macros.
# Line tables are enough for a crash's backtrace, and build faster than full debug info.
RUSTFLAGS="${flags[*]}" CARGO_PROFILE_RELEASE_DEBUG=line-tables-only \
  cargo build --release -q -p ringside-fuzz --features libfuzzer --bins \
  --target "$triple" --target-dir target/fuzz
bin=target/fuzz/$triple/release

failed=0
printf '%-10s %8s %12s %10s %8s\n' target seconds runs "inputs/s" crashes
for t in "${targets[@]}"; do
  mkdir -p "fuzz/artifacts/$t" "fuzz/regressions/$t"
  work=$(mktemp -d)
  log=$(mktemp)
  rc=0
  # New corpus entries go to a scratch folder; the committed seeds are only read.
  "$bin/$t" ${FUZZ_SEED:+-seed="$FUZZ_SEED"} -max_total_time="$seconds" -print_final_stats=1 -timeout=20 -rss_limit_mb=2048 -max_len=65536 \
    -artifact_prefix="fuzz/artifacts/$t/" "$work" "fuzz/corpus/$t" "fuzz/regressions/$t" >"$log" 2>&1 || rc=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  crashes=0
  if [ "$rc" -ne 0 ]; then
    crashes=1
    failed=1
    tail -40 "$log"
  fi
  printf '%-10s %8s %12s %10s %8s\n' "$t" "$seconds" "${runs:-?}" "${rate:-?}" "$crashes"
  rm -rf "$work" "$log"
done
exit "$failed"
