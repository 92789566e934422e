#!/usr/bin/env bash
# Builds the toolkit and its tests with ASan + UBSan (clang, build-sanitize/, shared with
# scripts/fuzz.sh) and runs the whole test suite there; with --thread, a TSan build
# (build-tsan/) of the threaded paths' suites (training shards, TBB data generation, loading and
# the cache, plugin loading) and runs those. Any sanitizer report fails the test that made it.
#
# Usage: bash scripts/sanitize.sh [--thread]
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$repo/scripts/sanitizer_env.sh"
bash "$repo/scripts/setup.sh" >/dev/null 2>&1 || INTERACT2AR_SKIP_BUILD=1 bash "$repo/scripts/setup.sh"
install_sanitizer_packages
export INTERACT2AR_PROGRESS=plain
start=$(date +%s)
if [ "${1:-}" = "--thread" ]; then
  build="${BUILD_DIR:-$repo/build-tsan}"
  suites=(training_tests data_tests synth_tests plugin_registry_tests)
  sanitizer_build "$build" thread "${suites[@]}" interact2ar_plugins tsan_parallel_check
  # First, that this build sees a race in a parallel loop and none in a correct one.
  "$build/bin/tsan_parallel_check" clean
  if "$build/bin/tsan_parallel_check" race 2>"$build/race.log" || ! grep -q "ThreadSanitizer: data race" "$build/race.log"; then
    echo "[sanitize] TSan did not report the planted race (see $build/race.log)" >&2
    exit 1
  fi
  echo "[sanitize] TSan: the planted race is reported, the correct loops are clean" >&2
  # Run as the suites' executables (some are split per test for ctest).
  cd "$build/tests"
  for s in "${suites[@]}"; do
    echo "[sanitize] TSan: $s" >&2
    OMP_NUM_THREADS=1 "$build/bin/$s"
  done
else
  build="${BUILD_DIR:-$repo/build-sanitize}"
  sanitizer_build "$build" address
  cd "$build"
  ctest -j "${JOBS:-2}" --output-on-failure --timeout 1800
fi
echo "[sanitize] clean in $(( $(date +%s) - start )) s" >&2
