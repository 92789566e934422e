#!/usr/bin/env bash
# The motion-energy diagnosis of docs/results.md ("Why samples froze"), from a build and the
# quickstart's outputs (dataset, model, full-body evaluator; scripts/quickstart.sh makes them) and
# Table 2's autoregressive model (scripts/evaluation.sh):
#   1. the training variants of experiments/motion_energy/*.json, each trained unless its
#      checkpoint exists (one change at a time to the quickstart recipe);
#   2. experiments/motion_energy/sampling.json (guidance and eta on the trained models) and
#      training.json (the variants), written to runs/motion_energy/{sampling,training}/;
#   3. both tables copied to docs/results/motion_energy_{sampling,training}.md.
# Times are printed per step and in total.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$here/scripts/cpu_kernels.sh"  # the CPU kernels the documented numbers were measured with
exe="${BUILD_DIR:-$here/build}/bin/interact2ar"
cd "$here"
timed() { local t0=$SECONDS; "$@"; echo "[motion_energy.sh] $((SECONDS - t0)) s: $*"; }
for needed in runs/quickstart/checkpoint.pt runs/evaluators/positions_full/evaluator.pt runs/table2/autoregressive/checkpoint.pt; do
  [[ -f $needed ]] || { echo "motion_energy.sh: $needed is missing (scripts/quickstart.sh, then scripts/evaluation.sh make it)" >&2; exit 1; }
done
for v in uniform_crops no_distance_map fine_tuned_text velocity_loss min_snr longer autoregressive_velocity_loss; do
  [[ -f runs/motion_energy/$v/checkpoint.pt ]] || timed "$exe" train "experiments/motion_energy/$v.json"
done
mkdir -p docs/results
for t in sampling training; do
  timed "$exe" evaluate "experiments/motion_energy/$t.json"
  cp "runs/motion_energy/$t/table.md" "docs/results/motion_energy_$t.md"
done
echo "[motion_energy.sh] total $SECONDS s"
