#!/usr/bin/env bash
# The adaptive scenarios (docs/generation.md): trains the small autoregressive model
# (experiments/autoregressive_small.json, on the quickstart dataset) unless its checkpoint exists,
# then runs each scenario file of experiments/scenarios/ on it, under runs/scenarios/:
#   composition  a prompt schedule: handshake, then hug (memory carries the motion across)
#   disturbance  person 2 displaced 0.6 m and turned 30 degrees before frame 60
#   four_people  couples (A, B) and (C, D), then (B, C) on a third prompt
# Run scripts/quickstart.sh (or at least `interact2ar data synth --out
# runs/quickstart/synthetic_interx --preset quickstart --seed 0`) first.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$here/scripts/cpu_kernels.sh"  # the CPU kernels the documented numbers were measured with
exe="${BUILD_DIR:-$here/build}/bin/interact2ar"
cd "$here"
[[ -d runs/quickstart/synthetic_interx ]] || "$exe" data synth --out runs/quickstart/synthetic_interx --preset quickstart --seed 0
ckpt=runs/autoregressive_small/checkpoint.pt
if [[ ! -f "$ckpt" ]]; then
  "$exe" train experiments/autoregressive_small.json
fi
"$exe" generate --checkpoint "$ckpt" --schedule experiments/scenarios/composition.json --seed 0 --out runs/scenarios/composition
"$exe" generate --checkpoint "$ckpt" --prompt "two people hug" --frames 150 --disturbances experiments/scenarios/disturbance.json \
  --seed 0 --out runs/scenarios/disturbance
"$exe" generate --checkpoint "$ckpt" --scene experiments/scenarios/four_people.json --seed 0 --out runs/scenarios/four_people
# The seam check of issue 6 on this trained small model: 150 frames of a handshake, four samples,
# raw windows and seam-blended ones (generate's default). Blended, every sample's velocity jump at
# window starts must be within 1.25x, and on the 3 frames after them within 1.5x, of the jump
# inside windows; the raw figures are printed for comparison.
"$exe" generate --checkpoint "$ckpt" --prompt "two people shake hands" --frames 150 --num-samples 4 --seed 1 --no-render \
  --seam-blend 0 --out runs/scenarios/seams_raw
"$exe" generate --checkpoint "$ckpt" --prompt "two people shake hands" --frames 150 --num-samples 4 --seed 1 --no-render \
  --out runs/scenarios/seams_blended
python3 - <<'PY'
import json, sys
ok = True
for name in ("seams_raw", "seams_blended", "composition"):
    summary = json.load(open(f"runs/scenarios/{name}/generate.json"))
    for k, sample in enumerate(summary["samples"]):
        s = sample["seams"]
        print(f"{name} sample {k}: seams {s['boundary_mean_m']:.4f} m, after {s['after_mean_m']:.4f} m, inside {s['inside_mean_m']:.4f} m "
              f"(ratio {s['ratio']:.2f}, after {s['after_ratio']:.2f})")
        if name != "seams_raw" and (s["ratio"] > 1.25 or s["after_ratio"] > 1.5):
            print(f"  FAIL: {name} sample {k} has seams rougher than inside its windows", file=sys.stderr)
            ok = False
sys.exit(0 if ok else 1)
PY
echo "renders: runs/scenarios/{composition,disturbance,four_people}/sample-0/render.mp4 (and sheet.png)"
