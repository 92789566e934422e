#!/usr/bin/env bash
# The evaluation of docs/results.md at small scale, from nothing but a build:
#   1. the quickstart dataset (skipped when present);
#   2. the compared models, each trained unless its checkpoint exists, all with the recipe of
#      experiments/evaluation/table2_recipe.json: the quickstart multi-head model (whole sequences;
#      the quickstart job trains it), experiments/evaluation/table2_autoregressive.json
#      (Interact2Ar, windows with mixed memory), table2_intergen.json (InterGen), table2_t2m.json
#      and table2_intermask.json (T2M and InterMask, learned baselines: each splits the same steps
#      between its two stages);
#   3. the six evaluators of experiments/evaluation/evaluator_*.json (unless trained; one of them,
#      positions_full_150, on 150-frame crops for Table 3);
#   4. the models of the memory-conditioning ablation, experiments/evaluation/memory_conditioning_training.json
#      (Table 2's autoregressive model, per-step and step-free memory, two training seeds each),
#      and Table 3's, table3_training.json (the same model trained with each other memory), unless trained;
#   5. Table 2's five generative rows trained on all 40 actions (table2_all_actions_<row>.json), unless trained;
#   6. the guidance chosen on the validation split, experiments/evaluation/guidance_validation.json
#      (to runs/evaluation/guidance_validation/), then
#      Tables 1-3: experiments/evaluation/table{1_evaluators,2_comparison,3_memory}.json, written
#      to runs/evaluation/table<k>/ (table.md, findings.md, results.json, side_by_side.png), the
#      memory-conditioning ablation, memory_conditioning_ablation.json, to runs/evaluation/memory_conditioning/,
#      and on all 40 actions the guidance (guidance_validation_all_actions.json) and Table 2
#      (table2_all_actions.json), each to runs/evaluation/<its name>/;
#   7. the tables, findings and both Table 2 pictures copied to docs/results/ (what docs/results.md links).
# Pass --retrain to train the evaluators again. Times are printed per step and in total.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$here/scripts/cpu_kernels.sh"  # the CPU kernels the documented numbers were measured with
exe="${BUILD_DIR:-$here/build}/bin/interact2ar"
cd "$here"
retrain=0
[[ "${1:-}" == "--retrain" ]] && retrain=1
timed() { local t0=$SECONDS; "$@"; echo "[evaluation.sh] $((SECONDS - t0)) s: $*"; }
[[ -d runs/quickstart/synthetic_interx ]] || timed "$exe" data synth --out runs/quickstart/synthetic_interx --preset quickstart --seed 0
[[ -f runs/quickstart/checkpoint.pt ]] || timed "$exe" run experiments/quickstart.json
for m in autoregressive intergen t2m intermask; do
  [[ -f runs/table2/$m/checkpoint.pt ]] || timed "$exe" train "experiments/evaluation/table2_$m.json"
done
for v in positions_full positions_body positions_hands rotations positions_full_no_velocities positions_full_150; do
  if [[ $retrain == 1 || ! -f runs/evaluators/$v/evaluator.pt ]]; then
    timed "$exe" train-evaluator "experiments/evaluation/evaluator_$v.json"
  fi
done
[[ -f runs/memory_conditioning/run-003/checkpoint.pt ]] || timed "$exe" run experiments/evaluation/memory_conditioning_training.json
[[ -f runs/table3_training/run-006/checkpoint.pt ]] || timed "$exe" run experiments/evaluation/table3_training.json
for m in multihead autoregressive intergen t2m intermask; do
  [[ -f runs/table2_all_actions/$m/checkpoint.pt ]] || timed "$exe" train "experiments/evaluation/table2_all_actions_$m.json"
done
mkdir -p docs/results
for t in guidance_validation table1_evaluators table2_comparison table3_memory memory_conditioning_ablation \
         guidance_validation_all_actions table2_all_actions; do
  case $t in  # the name of the experiment's output_dir under runs/evaluation/
    table1_evaluators) k=table1 ;;
    table2_comparison) k=table2 ;;
    table3_memory) k=table3 ;;
    memory_conditioning_ablation) k=memory_conditioning ;;
    *) k=$t ;;
  esac
  timed "$exe" evaluate "experiments/evaluation/$t.json"
  cp "runs/evaluation/$k/table.md" "docs/results/$k.md"
  cp "runs/evaluation/$k/findings.md" "docs/results/${k}_findings.md"
done
for k in table2 table2_all_actions; do  # the pictures docs/results.md shows
  cp "runs/evaluation/$k/side_by_side.png" "docs/results/${k}_side_by_side.png"
done
echo "tables: runs/evaluation/{guidance_validation,table1,table2,table3,memory_conditioning,guidance_validation_all_actions,table2_all_actions}/table.md, copied with their findings to docs/results/"
echo "[evaluation.sh] total $SECONDS s"
