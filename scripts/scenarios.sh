#!/usr/bin/env bash
# The adaptive scenarios of the README: trains the small autoregressive model
# (experiments/autoregressive_small.json, on the quickstart dataset) unless its checkpoint exists,
# then runs each scenario file of experiments/scenarios/ on it, under runs/scenarios/:
#   composition  a prompt schedule: handshake, then hug (memory carries the motion across)
#   disturbance  person 2 displaced 0.6 m and turned 30 degrees before frame 60
#   four_people  couples (A, B) and (C, D), then (B, C) on a third prompt
# Run scripts/quickstart.sh (or at least `interact2ar data synth --out
# runs/quickstart/synthetic_interx --preset quickstart --seed 0`) first.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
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
echo "renders: runs/scenarios/{composition,disturbance,four_people}/sample-0/render.mp4 (and sheet.png)"
