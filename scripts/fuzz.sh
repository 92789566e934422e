#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan; build-sanitize/, shared with
# scripts/sanitize.sh), writes each target's seed corpus from the data it generates, and runs every
# target for SECONDS (default 600) on one core each, JOBS (default 2) at a time. Crashes, leaks,
# time-outs and out-of-memory inputs land in build-sanitize/fuzz/findings/<target>/; the
# corpora grow in build-sanitize/fuzz/corpus/<target>/. Prints per target: executions, coverage
# (libFuzzer's "cov" edges and "ft" features) and findings; exits non-zero when any target found one.
#
# Usage: bash scripts/fuzz.sh [seconds] [target...]     targets: npy npz bvh interx experiment
#                                                       plugin_options stream_commands checkpoint
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$repo/scripts/sanitizer_env.sh"
seconds="${1:-600}"
shift || true
targets=("$@")
[ "${#targets[@]}" -eq 0 ] && targets=(npy npz bvh interx experiment plugin_options stream_commands checkpoint)
build="${BUILD_DIR:-$repo/build-sanitize}"

bash "$repo/scripts/setup.sh" >/dev/null 2>&1 || INTERACT2AR_SKIP_BUILD=1 bash "$repo/scripts/setup.sh"
install_sanitizer_packages
sanitizer_build "$build" address interact2ar_fuzzers
export INTERACT2AR_PROGRESS=plain OMP_WAIT_POLICY=PASSIVE OMP_NUM_THREADS=1
# A fuzzer's malloc limit catches a single allocation a forged size asks for.
# Fork mode keeps a target running after a finding (each is saved), so one run finds them all.
fuzz_flags=(-rss_limit_mb=4096 -malloc_limit_mb=2048 -timeout=30 -max_len=1048576
            -fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1)

run_target() {
  local t="$1" corpus="$build/fuzz/corpus/$1" findings="$build/fuzz/findings/$1"
  mkdir -p "$corpus" "$findings"
  # Seeds: the target writes its own from the data it generates (one empty run).
  if ! INTERACT2AR_FUZZ_SEEDS="$corpus" "$build/fuzz/${t}_fuzz" -runs=0 "$corpus" >"$build/fuzz/$t.seed.log" 2>&1; then
    echo "[fuzz] $t: the seed run failed ($build/fuzz/$t.seed.log):" >&2
    tail -n 5 "$build/fuzz/$t.seed.log" >&2
    return 1
  fi
  "$build/fuzz/${t}_fuzz" "${fuzz_flags[@]}" -max_total_time="$seconds" -artifact_prefix="$findings/" "$corpus" \
    >"$build/fuzz/$t.log" 2>&1 || true
}

status=0
echo "[fuzz] ${#targets[@]} target(s), ${seconds} s each, ${JOBS:-2} at a time" >&2
start=$(date +%s)
running=0
for t in "${targets[@]}"; do
  run_target "$t" &
  running=$((running + 1))
  if [ "$running" -ge "${JOBS:-2}" ]; then wait -n || status=1; running=$((running - 1)); fi
done
while [ "$running" -gt 0 ]; do wait -n || status=1; running=$((running - 1)); done

# The last number a fork-mode status line ("#<execs>: cov: N ft: N corp: N exec/s N ...") has
# after `label` ("?" when the log has none).
last_number() {
  local n
  n=$( (grep -oE "$1 ?[0-9]+" "$2" 2>/dev/null || true) | tail -n 1 | grep -oE '[0-9]+$' || true)
  echo "${n:-?}"
}

printf '%-16s %12s %8s %8s %8s %s\n' target executions exec/s cov ft findings
for t in "${targets[@]}"; do
  log="$build/fuzz/$t.log"
  found=$(find "$build/fuzz/findings/$t" -type f 2>/dev/null | wc -l)
  execs=$(last_number '^#' "$log")
  rate="?"
  [ "$execs" = "?" ] || rate=$((execs / seconds))  # the run's mean (the log's exec/s is the last job's)
  printf '%-16s %12s %8s %8s %8s %s\n' "$t" "$execs" "$rate" "$(last_number 'cov:' "$log")" "$(last_number 'ft:' "$log")" "$found"
  [ "$found" -eq 0 ] || status=1
done
echo "[fuzz] done in $(( $(date +%s) - start )) s" >&2
exit "$status"
