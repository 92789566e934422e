#!/usr/bin/env bash
# The README's main job: set-up, then the most complete pipeline the toolkit has today:
#   1. the synthetic Inter-X dataset, quickstart preset (1,500 sequences, seed 0), its figures
#      (data stats) and a picture of all 40 actions (data sheet), under runs/quickstart/;
#   2. the plugins, and the memory-strategy ablation experiment (Table 3's strategies), writing
#      tables and pictures under runs/memory_ablation/.
# Training, generation and evaluation join here as they land (issues 5-7).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${BUILD_DIR:-$here/build}"
bash "$here/scripts/setup.sh"
cd "$here"
exe="$build_dir/bin/interact2ar"
data=runs/quickstart/synthetic_interx
"$exe" data synth --out "$data" --preset quickstart --seed 0
"$exe" data stats "$data" --json runs/quickstart/synthetic_interx_stats.json > runs/quickstart/synthetic_interx_stats.txt
tail -n 1 runs/quickstart/synthetic_interx_stats.txt
"$exe" data sheet "$data" --out runs/quickstart/synthetic_actions.png --columns 4 --frames 5 \
  --title "Synthetic Inter-X, quickstart preset (seed 0): the first sequence of each of the 40 actions"
"$exe" plugins
"$exe" run experiments/memory_ablation.json
echo
cat runs/memory_ablation/summary.md
echo
echo "dataset:  $data (figures: runs/quickstart/synthetic_interx_stats.txt, picture: runs/quickstart/synthetic_actions.png)"
echo "pictures: runs/memory_ablation/memory_comparison.png and runs/memory_ablation/run-*/memory_timeline.png"
