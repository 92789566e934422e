# Sourced by scripts/sanitize.sh and scripts/fuzz.sh: the packages and configuration of the
# sanitizer build (clang, ASan + UBSan, with the libFuzzer targets), and the run-time options.
#   sanitizer_build <build dir> <address|thread> [cmake targets...]
# libtorch, TBB and OpenMP are not instrumented; what they do is not checked (docs/reliability.md).

sanitizer_packages=(clang libclang-rt-14-dev llvm)

install_sanitizer_packages() {
  local missing=() p status
  for p in "${sanitizer_packages[@]}"; do
    status="$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)"
    [ "$status" = "install ok installed" ] || missing+=("$p")
  done
  [ "${#missing[@]}" -eq 0 ] && return 0
  local as_root=()
  [ "$(id -u)" -ne 0 ] && as_root=(sudo)
  echo "[sanitize] installing ${missing[*]}" >&2
  "${as_root[@]}" apt-get update -q
  DEBIAN_FRONTEND=noninteractive "${as_root[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
}

sanitizer_build() {
  local dir="$1" kind="$2"
  shift 2
  local fuzz=OFF
  [ "$kind" = address ] && fuzz=ON
  mkdir -p "$dir"
  cmake -S "$repo" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DINTERACT2AR_SANITIZE="$kind" -DINTERACT2AR_FUZZ="$fuzz" >"$dir/configure.log" 2>&1 \
    || { cat "$dir/configure.log" >&2; return 1; }
  cmake --build "$dir" -j "${JOBS:-2}" ${1:+--target "$@"}
}

# Leaks inside libtorch's and OpenMP's start-up (thread pools, registries kept for the process's
# life) are theirs, not ours; a leak with a frame of the project's code is still reported.
export LSAN_OPTIONS="suppressions=$repo/tests/sanitizers/lsan.supp:print_suppressions=0"
# The runtime is shared (-shared-libsan) and loaded as a dependency, after libc: its link-order
# check would refuse that.
export ASAN_OPTIONS="verify_asan_link_order=0:detect_odr_violation=0:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# TSan's symbolizer shortens long template names (tests/sanitizers/llvm-symbolizer says why).
export TSAN_OPTIONS="suppressions=$repo/tests/sanitizers/tsan.supp:halt_on_error=1:second_deadlock_stack=1:external_symbolizer_path=$repo/tests/sanitizers/llvm-symbolizer"
