#!/usr/bin/env bash
# The README's main job: set-up, then the most complete pipeline the toolkit has today — list the
# plugins and run the memory-strategy ablation experiment (Table 3's strategies), writing tables
# and pictures under runs/memory_ablation/.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${BUILD_DIR:-$here/build}"
bash "$here/scripts/setup.sh"
cd "$here"
"$build_dir/bin/interact2ar" plugins
"$build_dir/bin/interact2ar" run experiments/memory_ablation.json
echo
cat runs/memory_ablation/summary.md
echo
echo "pictures: runs/memory_ablation/memory_comparison.png and runs/memory_ablation/run-*/memory_timeline.png"
