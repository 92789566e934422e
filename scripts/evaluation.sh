#!/usr/bin/env bash
# The evaluation of docs/results.md at small scale, from nothing but a build:
#   1. the quickstart dataset (skipped when present);
#   2. the three compared models, each trained unless its checkpoint exists: the quickstart
#      multi-head model (whole sequences; the quickstart job trains it), experiments/
#      autoregressive_small.json (Interact2Ar, windows with mixed memory) and
#      experiments/intergen_small.json (the InterGen-style baseline);
#   3. the four evaluators of experiments/evaluation/evaluator_*.json (unless trained);
#   4. Tables 1-3: experiments/evaluation/table{1_evaluators,2_comparison,3_memory}.json, written
#      to runs/evaluation/table*/table.md (Table 3: runs/evaluation/table3/summary.md).
# Pass --retrain to train the evaluators again. Times are printed per step.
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
[[ -f runs/autoregressive_small/checkpoint.pt ]] || timed "$exe" train experiments/autoregressive_small.json
[[ -f runs/intergen_small/checkpoint.pt ]] || timed "$exe" train experiments/intergen_small.json
for v in positions_full positions_body positions_hands rotations; do
  if [[ $retrain == 1 || ! -f runs/evaluators/$v/evaluator.pt ]]; then
    timed "$exe" train-evaluator "experiments/evaluation/evaluator_$v.json"
  fi
done
timed "$exe" evaluate experiments/evaluation/table1_evaluators.json
timed "$exe" evaluate experiments/evaluation/table2_comparison.json
timed "$exe" evaluate experiments/evaluation/table3_memory.json
echo "tables: runs/evaluation/table1/table.md runs/evaluation/table2/table.md runs/evaluation/table3/summary.md"
