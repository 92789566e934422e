#!/usr/bin/env bash
# The README's test command: set-up (packages, build) and the whole test suite.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${BUILD_DIR:-$here/build}"
bash "$here/scripts/setup.sh"
cd "$build_dir"
# Progress bars in tests print plain log lines.
export INTERACT2AR_PROGRESS=plain
ctest -j "${JOBS:-2}" --output-on-failure --timeout 600
