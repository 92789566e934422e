#!/usr/bin/env bash
# The motion-energy diagnosis of docs/motion_energy.md, from a build and the
# quickstart's outputs (dataset, model, full-body evaluator; scripts/quickstart.sh makes them) and
# Table 2's autoregressive model (scripts/evaluation.sh):
#   1. the training variants of experiments/motion_energy/*.json, each trained unless its
#      checkpoint exists (one change at a time to the quickstart recipe);
#   2. experiments/motion_energy/sampling.json (guidance and eta on the trained models) and
#      training.json (the variants), written to runs/motion_energy/{sampling,training}/;
#   3. both tables and their findings copied to docs/results/motion_energy_{sampling,training}*.md;
#   4. the autoregressive models' raw seams, printed, and with seam inpainting;
#   5. the seam after 60 ground-truth frames (generate --continue), and `probe` of each model;
#   6. the v-predicting models, width, training length and the input skip: probe, raw seams and speed;
#   7. the copy test: three models trained on diffusion steps below 100 only, probed;
#   8. the moving average: the velocity-loss recipe's raw weights against its averages at 0.99 and 0.999.
# Times are printed per step and in total.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$here/scripts/cpu_kernels.sh"  # the CPU kernels the documented numbers were measured with
exe="${BUILD_DIR:-$here/build}/bin/interact2ar"
cd "$here"
timed() { local t0=$SECONDS; "$@"; echo "[motion_energy.sh] $((SECONDS - t0)) s: $*"; }
# One row of raw seams: model, prompt, K, from runs/motion_energy/seams/generate.json (four samples).
seam_row() {
  python3 - "$1" "$2" "$3" runs/motion_energy/seams/generate.json <<'PY'
import json, sys
g = json.load(open(sys.argv[4]))
seams = [s["seams"] for s in g["samples"]]
span = lambda key: f"{min(s[key] for s in seams):.0f}-{max(s[key] for s in seams):.0f}"
ratio = [s["jerk_ratio"] for s in seams]
speed = sum(s["statistics"]["mean_speed_m_per_s"] for s in g["samples"]) / len(g["samples"])
print(f"{sys.argv[1]:40s} {sys.argv[2]:28s} K={sys.argv[3]} seam {span('jerk_seam_m_per_s3')} inside {span('jerk_inside_m_per_s3')} "
      f"ratio {min(ratio):.2f}-{max(ratio):.2f} speed {speed:.3f} m/s")
PY
}
# The raw-seam rows (K = 0) of one model for the three prompts: model, label, then generate's extra options.
prompt_seams() {
  local m=$1 label=$2
  shift 2
  for prompt in "two people shake hands" "one person pushes the other" "two people dance together"; do
    "$exe" --log-level warn generate --checkpoint "$m/checkpoint.pt" --prompt "$prompt" --frames 150 --num-samples 4 --guidance 1.5 \
      --seed 1 --seam-blend 0 --no-render --out runs/motion_energy/seams "$@" >/dev/null
    seam_row "$label" "$prompt" 0
  done
}
for needed in runs/quickstart/checkpoint.pt runs/evaluators/positions_full/evaluator.pt runs/table2/autoregressive/checkpoint.pt \
              runs/memory_conditioning/run-000/checkpoint.pt; do
  [[ -f $needed ]] || { echo "motion_energy.sh: $needed is missing (scripts/quickstart.sh, then scripts/evaluation.sh make it)" >&2; exit 1; }
done
for v in uniform_crops no_distance_map fine_tuned_text velocity_loss min_snr longer autoregressive_velocity_loss autoregressive_memory_noise \
         autoregressive_seam_given autoregressive_seam_given_min_snr autoregressive_v_prediction autoregressive_velocity_loss_v_prediction \
         autoregressive_v_prediction_min_snr autoregressive_v_prediction_v_loss autoregressive_short autoregressive_short_v \
         autoregressive_short_wide autoregressive_short_wide_v autoregressive_velocity_loss_short autoregressive_velocity_loss_long \
         autoregressive_velocity_loss_input_skip copy_velocity_loss copy_repr_only copy_repr_only_input_skip \
         autoregressive_velocity_loss_ema_0999; do
  [[ -f runs/motion_energy/$v/checkpoint.pt ]] || timed "$exe" train "experiments/motion_energy/$v.json"
done
mkdir -p docs/results
for t in sampling training; do
  timed "$exe" evaluate "experiments/motion_energy/$t.json"
  cp "runs/motion_energy/$t/table.md" "docs/results/motion_energy_$t.md"
  cp "runs/motion_energy/$t/findings.md" "docs/results/motion_energy_${t}_findings.md"
done
# The autoregressive models' raw seams: 150 frames of four prompts, four samples each, no blending;
# the jerk across seams against inside windows, and inside windows against the data's.
for m in runs/table2/autoregressive runs/motion_energy/autoregressive_velocity_loss runs/motion_energy/autoregressive_memory_noise; do
  for prompt in "two people shake hands" "one person pushes the other" "two people hug" "two people dance together"; do
    "$exe" --log-level warn generate --checkpoint "$m/checkpoint.pt" --prompt "$prompt" --frames 150 --num-samples 4 --guidance 1.5 \
      --seam-blend 0 --no-render --out runs/motion_energy/seams >/dev/null
    python3 - "$m" "$prompt" runs/motion_energy/seams/generate.json <<'PY'
import json, statistics, sys
g = json.load(open(sys.argv[3]))
seams = [s["seams"] for s in g["samples"]]
inside = statistics.mean(s["jerk_inside_m_per_s3"] for s in seams)
data = g["data_reference"][0]["statistics"]["mean_jerk_m_per_s3"]
print(f"{sys.argv[1]:45s} {sys.argv[2]:30s} seam/inside jerk {statistics.mean(s['jerk_ratio'] for s in seams):5.2f}  "
      f"inside {inside:6.0f} m/s^3 = {inside / data:4.1f}x the data's")
PY
  done
done
# Seam inpainting on raw windows (docs/motion_energy.md): 0, 4 and 8 frames fixed, seed 1; the last
# two models were trained with 8 given frames.
given_models="runs/motion_energy/autoregressive_velocity_loss runs/motion_energy/autoregressive_seam_given runs/motion_energy/autoregressive_seam_given_min_snr"
for m in runs/memory_conditioning/run-000 $given_models; do
  for prompt in "two people shake hands" "one person pushes the other" "two people dance together"; do
    for k in 0 4 8; do
      "$exe" --log-level warn generate --checkpoint "$m/checkpoint.pt" --prompt "$prompt" --frames 150 --num-samples 4 --guidance 1.5 \
        --seed 1 --seam-blend 0 --seam-inpaint "$k" --no-render --out runs/motion_energy/seams >/dev/null
      seam_row "$m" "$prompt" "$k"
    done
  done
done
# One window after the first 60 frames of two test sequences per action: the only seam is where
# the model's frames meet true ones. Then what each denoiser reads of its input.
for m in $given_models; do
  for sequence in G032T000A001R000:"two people shake hands" G002T000A001R000:"two people shake hands" \
                  G023T000A007R000:"one person pushes the other" G033T000A007R000:"one person pushes the other" \
                  G023T000A021R000:"two people dance together" G021T000A021R000:"two people dance together"; do
    for k in 0 8; do
      "$exe" --log-level warn generate --checkpoint "$m/checkpoint.pt" --prompt "${sequence#*:}" --frames $((30 - k)) --num-samples 4 \
        --guidance 1.5 --seed 1 --seam-blend 0 --seam-inpaint "$k" --continue "runs/quickstart/synthetic_interx/motions/${sequence%%:*}" \
        --continue-frames 60 --no-render --no-data-reference --out runs/motion_energy/continued >/dev/null
      python3 - "$m" "${sequence%%:*}" "$k" runs/motion_energy/continued/generate.json <<'PY'
import json, sys
seams = [s["seams"] for s in json.load(open(sys.argv[4]))["samples"]]
step = [100 * s["boundary_mean_m"] for s in seams]
print(f"{sys.argv[1]:40s} {sys.argv[2]} K={sys.argv[3]} step after the true frames {min(step):.1f}-{max(step):.1f} cm")
PY
    done
  done
  "$exe" --log-level warn probe --checkpoint "$m/checkpoint.pt" --out "$m/probe.json"
done
# The v-predicting models (model.prediction), width and length at 700 / 2,100 / 6,300 steps, and
# the input skip (model.denoiser.input_skip): what each reads of its input, and its raw seams and
# speed as above (K = 0).
compared="runs/motion_energy/autoregressive_v_prediction runs/motion_energy/autoregressive_velocity_loss_v_prediction
          runs/motion_energy/autoregressive_v_prediction_min_snr runs/motion_energy/autoregressive_v_prediction_v_loss
          runs/motion_energy/autoregressive_short runs/motion_energy/autoregressive_short_v runs/motion_energy/autoregressive_short_wide
          runs/motion_energy/autoregressive_short_wide_v runs/motion_energy/autoregressive_velocity_loss_short
          runs/motion_energy/autoregressive_velocity_loss_long runs/motion_energy/autoregressive_velocity_loss_input_skip"
for m in $compared; do
  "$exe" --log-level warn probe --checkpoint "$m/checkpoint.pt" --out "$m/probe.json"
done
for m in $compared; do
  prompt_seams "$m" "$m"
done
# The copy test: trained only where the input is within 13 cm of the truth, can a denoiser learn to
# reproduce it? probe's root and pose columns say which part it does not.
for m in copy_velocity_loss copy_repr_only copy_repr_only_input_skip; do
  "$exe" --log-level warn probe --checkpoint "runs/motion_energy/$m/checkpoint.pt" --out "runs/motion_energy/$m/probe.json"
done
# The moving average: raw weights and averages (0.99: the recipe; 0.999), probe and raw seams.
ema_rows() {  # model, weights
  "$exe" --log-level warn probe --checkpoint "$1/checkpoint.pt" --weights "$2" --out "$1/probe_$2.json"
  prompt_seams "$1" "$1 ($2)" --weights "$2"
}
ema_rows runs/motion_energy/autoregressive_velocity_loss raw
ema_rows runs/motion_energy/autoregressive_velocity_loss ema
ema_rows runs/motion_energy/autoregressive_velocity_loss_ema_0999 ema
echo "[motion_energy.sh] total $SECONDS s"
