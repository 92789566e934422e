#!/usr/bin/env bash
# The README's main job: set-up, then
#   1. experiments/quickstart.json (job "quickstart"): the synthetic Inter-X dataset (quickstart
#      preset, seed 0), a small Interact2Ar model trained on it, samples of a few prompts with
#      renders, and the handshake check, under runs/quickstart/;
#   2. the dataset's figures (data stats) and a picture of all 40 actions (data sheet);
#   3. the memory-strategy ablation (Table 3's strategies): tables and pictures under
#      runs/memory_ablation/;
#   4. evaluation at small scale: a full-body position evaluator (trained unless it exists) and
#      the quickstart model against the ground truth, runs/quickstart/evaluation/table.md.
# The autoregressive scenarios and the paper's tables have scripts of their own (scenarios.sh,
# evaluation.sh): they train further models.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$here/scripts/cpu_kernels.sh"  # the CPU kernels the documented numbers were measured with
build_dir="${BUILD_DIR:-$here/build}"
bash "$here/scripts/setup.sh"
cd "$here"
exe="$build_dir/bin/interact2ar"
data=runs/quickstart/synthetic_interx
# Arguments go to `interact2ar run`: `--resume` continues an interrupted training or, after a
# finished one, only samples again (the dataset is rewritten only when its options changed).
"$exe" run experiments/quickstart.json "$@"
"$exe" data stats "$data" --json runs/quickstart/synthetic_interx_stats.json > runs/quickstart/synthetic_interx_stats.txt
tail -n 1 runs/quickstart/synthetic_interx_stats.txt
"$exe" data sheet "$data" --out runs/quickstart/synthetic_actions.png --columns 4 --frames 5 \
  --title "Synthetic Inter-X, quickstart preset (seed 0): the first sequence of each of the 40 actions"
"$exe" plugins
"$exe" run experiments/memory_ablation.json
# Evaluation at small scale: the full-body position evaluator (trained once, on all 40 actions),
# then the quickstart model against the ground truth (R-Precision, FID, MM Dist, Diversity,
# MultiModality). The paper's tables: scripts/evaluation.sh.
[[ -f runs/evaluators/positions_full/evaluator.pt ]] || "$exe" train-evaluator experiments/evaluation/evaluator_positions_full.json
"$exe" evaluate experiments/evaluation/quickstart_evaluation.json
echo
cat runs/quickstart/quickstart.md
echo
cat runs/memory_ablation/summary.md
echo
cat runs/quickstart/evaluation/table.md
echo
echo "model:    runs/quickstart/checkpoint.pt (loss curve: runs/quickstart/loss_curve.png)"
echo "samples:  runs/quickstart/samples/<prompt>/sample-<k>/render.mp4, sheet.png, P1.bvh, ... (summary: runs/quickstart/quickstart.md)"
echo "dataset:  $data (figures: runs/quickstart/synthetic_interx_stats.txt, picture: runs/quickstart/synthetic_actions.png)"
echo "pictures: runs/memory_ablation/memory_comparison.png and runs/memory_ablation/run-*/memory_timeline.png"
echo "evaluation: runs/quickstart/evaluation/table.md (evaluator: runs/evaluators/positions_full/)"
