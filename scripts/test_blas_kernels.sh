#!/usr/bin/env bash
# Run the numerically sensitive tests under each OpenBLAS kernel this CPU can execute.
#
# numpy's and scipy's bundled OpenBLAS (DYNAMIC_ARCH) pick a kernel for the CPU at import time;
# OPENBLAS_CORETYPE forces one.  Kernels differ in the last bits of a matrix product (FMA or not,
# AVX-512 or AVX2 blocking), which is what another machine does to the suite.  For each of
# Haswell, SkylakeX, Zen, Prescott and "unset" (the CPU's own choice) this script checks that the
# CPU has the instructions the kernel needs, asks threadpoolctl which kernel OpenBLAS really
# loaded, runs pytest with it and prints one line per kernel at the end.
#
# Usage: scripts/test_blas_kernels.sh [--all] [--kernels "Haswell Zen ..."] [-- PYTEST_ARGS...]
#   --all      the whole suite instead of the numerically sensitive part: tests/core, every
#              tests/*/core, tests/encoding (the chaotic circuits through the graph and
#              `analyze`), tests/report (the report's measurements against derived values) and
#              tests/campaign (campaign results against the layers' own sweeps)
#   --kernels  a subset of the kernels (the name "unset" leaves OPENBLAS_CORETYPE unset)
#   PYTEST_ARGS  passed to pytest after the test paths (e.g. -x, -k sync)
# Exit status: 0 if every covered kernel passed, 1 if one failed or was not honoured, 2 for bad
# usage.  Setup: scripts/setup.sh (threadpoolctl is pinned in requirements.txt).
set -uo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
py="$here/.venv/bin/python"
kernels=(Haswell SkylakeX Zen Prescott unset)
sensitive=(tests/core tests/encoding tests/fault_diagnosis/core tests/secure_estimation/core tests/report tests/campaign)
targets=("${sensitive[@]}")
pytest_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --all) targets=(tests); shift ;;
    --kernels) [ $# -ge 2 ] || { echo "test_blas_kernels: --kernels needs a list" >&2; exit 2; }
               read -r -a kernels <<< "$2"; shift 2 ;;
    --) shift; pytest_args=("$@"); break ;;
    -h|--help) sed -n '2,18p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "test_blas_kernels: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[ -x "$py" ] || { echo "test_blas_kernels: no $py; run scripts/setup.sh first" >&2; exit 2; }

flags=" $(grep -m1 '^flags' /proc/cpuinfo | cut -d: -f2) "
# CPU flags each kernel executes (OpenBLAS's own dispatch tests for the same ones).
needs() {
  case "$1" in
    Haswell|Zen) echo "avx2 fma" ;;
    SkylakeX) echo "avx512f avx512cd avx512bw avx512dq avx512vl" ;;
    Prescott) echo "sse3" ;;
    unset) echo "" ;;
    *) return 1 ;;
  esac
}
# The name threadpoolctl reports for a forced kernel: OpenBLAS runs Zen on the Haswell kernels
# and reports the Prescott kernels under their alias Katmai.
reported() {
  case "$1" in
    Zen) echo "Haswell" ;;
    Prescott) echo "Prescott|Katmai" ;;
    *) echo "$1" ;;
  esac
}
probe='import numpy, scipy.linalg, threadpoolctl
print(" ".join(sorted({i["architecture"] for i in threadpoolctl.threadpool_info()
                       if i["internal_api"] == "openblas"})) or "none")'

cd "$here"
summary=()
status=0
for k in "${kernels[@]}"; do
  if ! req="$(needs "$k")"; then
    echo "test_blas_kernels: unknown kernel '$k' (known: Haswell SkylakeX Zen Prescott unset)" >&2
    exit 2
  fi
  missing=""
  for f in $req; do
    [ "$f" = sse3 ] && f=pni            # /proc/cpuinfo calls SSE3 "pni"
    case "$flags" in *" $f "*) ;; *) missing="$missing $f" ;; esac
  done
  if [ -n "$missing" ]; then
    summary+=("$(printf '%-9s skipped: the CPU lacks%s' "$k" "$missing")")
    continue
  fi
  if [ "$k" = unset ]; then
    run=(env -u OPENBLAS_CORETYPE)
  else
    run=(env "OPENBLAS_CORETYPE=$k")
  fi
  arch="$("${run[@]}" "$py" -c "$probe" 2>&1 | tail -n 1)"
  if [ "$k" != unset ] && ! [[ "$arch" =~ ^($(reported "$k"))$ ]]; then
    summary+=("$(printf '%-9s NOT HONOURED: OpenBLAS loaded %s' "$k" "$arch")")
    status=1
    continue
  fi
  echo "=== OPENBLAS_CORETYPE=$k (OpenBLAS kernel: $arch): pytest ${targets[*]} ${pytest_args[*]}"
  log="$(mktemp)"
  start=$SECONDS
  "${run[@]}" "$py" -m pytest -q -p no:cacheprovider "${targets[@]}" "${pytest_args[@]}" 2>&1 \
    | tee "$log"
  rc=${PIPESTATUS[0]}
  result="$(grep -E '[0-9]+ (passed|failed|errors?|tests? collected)' "$log" | tail -n 1 \
            | sed 's/=//g; s/^ *//; s/ *$//')"
  rm -f "$log"
  [ "$rc" -eq 0 ] && verdict=PASS || { verdict=FAIL; status=1; }
  summary+=("$(printf '%-9s %-4s kernel %-8s %s (%d s)' "$k" "$verdict" "$arch" "${result:-no summary, exit $rc}" $((SECONDS - start)))")
done

echo
echo "OpenBLAS kernels covered on $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'):"
printf '  %s\n' "${summary[@]}"
exit $status
