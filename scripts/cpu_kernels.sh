# Sourced by the scripts that reproduce the documented numbers (quickstart.sh, scenarios.sh,
# evaluation.sh): pins the CPU kernels the libraries pick at start-up, so a training run is the
# one measured in docs/ on any x86-64 CPU with AVX2 and FMA, not only on the development
# machine's.
#
# Why: a training run turns a last-bit difference into another model (docs/jobs/train.md,
# `threads`), and the libraries choose their kernels by CPU: OpenBLAS (sgemm) picks Haswell
# kernels on the development machine (an AMD EPYC) but SkylakeX ones on an AVX-512 Intel CPU,
# whose sums round differently; ATen and oneDNN dispatch by instruction set as well. These
# are the choices made on the development machine, written out (the same results there, tested
# bit-for-bit over 300 quickstart steps). A variable already set is kept, so
# `OPENBLAS_CORETYPE=SkylakeX bash scripts/quickstart.sh` still works; on a CPU without AVX2 or
# FMA nothing is pinned (the Haswell kernels would not run there).
if grep -qw avx2 /proc/cpuinfo 2>/dev/null && grep -qw fma /proc/cpuinfo 2>/dev/null; then
  export OPENBLAS_CORETYPE="${OPENBLAS_CORETYPE:-Haswell}"
  export ATEN_CPU_CAPABILITY="${ATEN_CPU_CAPABILITY:-avx2}"
  export DNNL_MAX_CPU_ISA="${DNNL_MAX_CPU_ISA:-AVX2}"
fi
