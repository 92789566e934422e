#!/usr/bin/env bash
# Does a small version of the evaluation pipeline give the same numbers on this machine as on the
# one that recorded experiments/reproduction/reference.json? Under the pinned kernels of
# cpu_kernels.sh, with 2 threads everywhere: a 600-sequence synthetic set, an evaluator and a
# small model trained 200 steps each, an evaluation with 2 replications (about 2.5 minutes on 2
# cores), then the numbers of each stage compared with the reference, exactly (docs/results.md,
# "Reproduction on another machine"). A difference is a finding, not a failure: the script
# exits 0 when the pipeline ran, whatever the comparison says.
#
#   scripts/reproduction_check.sh            run and compare
#   scripts/reproduction_check.sh --record   run and write the reference (machine, date, commit)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$here/scripts/cpu_kernels.sh"
exe="${BUILD_DIR:-$here/build}/bin/interact2ar"
cd "$here"
runs=runs/reproduction
reference=experiments/reproduction/reference.json
rm -rf "$runs"
mkdir -p "$runs"
t0=$SECONDS
"$exe" --threads 2 data synth --out "$runs/synthetic_interx" --preset quickstart --sequences 600 --seed 0 > "$runs/log.txt"
"$exe" --threads 2 data stats "$runs/synthetic_interx" --json "$runs/data_stats.json" >> "$runs/log.txt"
"$exe" --threads 2 train-evaluator experiments/reproduction/evaluator.json >> "$runs/log.txt" 2>&1
"$exe" --threads 2 train experiments/reproduction/model.json >> "$runs/log.txt" 2>&1
"$exe" --threads 2 evaluate experiments/reproduction/evaluation.json >> "$runs/log.txt" 2>&1
python3 scripts/reproduction_check.py fingerprint "$runs" "$runs/fingerprint.json"
# The processor by name and by family / model / stepping (one name covers several generations).
cpu_field() { grep -m1 "^$1" /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'; }
cpu="$(cpu_field 'model name') (family $(cpu_field 'cpu family'), model $(cpu_field 'model[[:space:]]*:' | head -1), stepping $(cpu_field stepping))"
echo "reproduction check: $((SECONDS - t0)) s on $cpu (OPENBLAS_CORETYPE=${OPENBLAS_CORETYPE:-} ATEN_CPU_CAPABILITY=${ATEN_CPU_CAPABILITY:-} DNNL_MAX_CPU_ISA=${DNNL_MAX_CPU_ISA:-})"
if [[ "${1:-}" == "--record" ]]; then
  python3 scripts/reproduction_check.py record "$runs/fingerprint.json" "$reference" "$cpu, 2 threads" "$(git rev-parse --short HEAD)"
  echo "recorded $reference"
else
  python3 scripts/reproduction_check.py compare "$runs/fingerprint.json" "$reference"
fi
