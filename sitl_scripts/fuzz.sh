#!/usr/bin/env bash
# Bounded fuzzing of riskroute's input readers and of the mission upload/download state machines
# (not part of the test suite; see docs/FUZZING.md).
#
#   sitl_scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]
#
# Targets: scenario geojson plan_check osm_pbf npy upload. Runs each (default: all six) for
# SECONDS_PER_TARGET (default 60) on one core, starting from the committed seeds in
# fuzz/seeds/<target>/ plus the working corpus kept in fuzz/target/corpus/<target>/ (not
# committed), then prints executions and crashes per target.
# Crash inputs land in fuzz/target/artifacts/<target>/; replay one with
#   RUSTC_BOOTSTRAP=1 cargo fuzz run -s none -a <target> <file>
#
# Needs cargo-fuzz (`cargo install cargo-fuzz`). cargo-fuzz passes -Z flags to rustc, which only
# nightly accepts; RUSTC_BOOTSTRAP=1 lets the stable toolchain take them (this machine has only
# stable). We fuzz without a sanitizer (-s none: safe Rust needs no ASan, and it runs ~2x faster)
# and with debug assertions (-a), so integer overflow panics are found too. Override with
# FUZZ_SANITIZER=address.
set -euo pipefail
cd "$(dirname "$0")/.."

SECS="${1:-60}"
shift || true
TARGETS=("$@")
if [ ${#TARGETS[@]} -eq 0 ]; then
  TARGETS=(scenario geojson plan_check osm_pbf npy upload terrain)
fi
SAN="${FUZZ_SANITIZER:-none}"
export RUSTC_BOOTSTRAP=1

if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "cargo-fuzz is not installed: cargo install cargo-fuzz" >&2
  exit 2
fi

echo "== building fuzz targets (sanitizer: $SAN, debug assertions on)"
cargo fuzz build -s "$SAN" -a 2>&1 | tail -n 3

summary=()
status=0
for t in "${TARGETS[@]}"; do
  corpus="fuzz/target/corpus/$t"
  arts="fuzz/target/artifacts/$t/"
  mkdir -p "$corpus" "$arts"
  log="fuzz/target/$t.log"
  echo "== $t: ${SECS}s"
  set +e
  # timeout: a hard bound even if libFuzzer hangs; -timeout: per-input bound (a hang is a bug);
  # -rss_limit_mb / -malloc_limit_mb: an input that makes us allocate > 2 GiB is a bug too.
  timeout --kill-after=30 $((SECS + 120)) \
    cargo fuzz run -s "$SAN" -a "$t" "$corpus" "fuzz/seeds/$t" -- \
      -max_total_time="$SECS" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=2048 \
      -artifact_prefix="$arts" -print_final_stats=1 >"$log" 2>&1
  rc=$?
  set -e
  execs=$( (grep -a -o 'stat::number_of_executed_units: *[0-9]*' "$log" || true) | grep -o '[0-9]*$' | tail -1 || true)
  crashes=$(find "$arts" -type f | wc -l)
  [ $rc -ne 0 ] && status=1
  summary+=("$(printf '%-12s %10s execs  %3d artifact(s)  exit %d' "$t" "${execs:-?}" "$crashes" "$rc")")
  if [ $rc -ne 0 ]; then
    grep -a -m 5 -E 'panicked|ERROR|SUMMARY' "$log" || true
  fi
done
echo "== summary (${SECS}s per target; logs in fuzz/target/<target>.log)"
printf '%s\n' "${summary[@]}"
exit $status
