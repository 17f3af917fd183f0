#!/usr/bin/env bash
# Mutation testing of the central core modules with mutmut (pinned in requirements.txt).
#
# Not part of the default suite: it takes tens of minutes.  Each module is mutated on its own,
# in a scratch copy of the tree, and every mutant is run only against that module's fast unit
# tests (mutmut runs just the tests that reach the mutated function), so a run is bounded.
#
#   scripts/mutation_test.sh                  # every module below
#   scripts/mutation_test.sh detector link    # only these (names as in the table)
#
# Environment: MUTATION_OUT (default out/mutation) keeps one folder per module with mutmut's
# state, survivors.txt (the surviving mutants, as diffs) and stats.json; MUTATION_CHILDREN
# (default 2) is the number of mutants run in parallel; MUTATION_EVERY (1, 2, 5 or 10; default 1)
# runs a deterministic sample: only the mutants whose number within their function is a multiple
# of it (mutmut numbers each function's mutants 1, 2, ...; the sample is the glob
# '*__mutmut_*0' for 10, '*__mutmut_*[05]' for 5, '*__mutmut_*[02468]' for 2).  survivors.txt
# also shows the mutants no fast test reaches ("no tests").  The last lines printed are the
# score per module: killed / (killed + survived), timeouts and crashes counted as killed.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
py="$here/.venv/bin/python"
out="${MUTATION_OUT:-$here/out/mutation}"
children="${MUTATION_CHILDREN:-2}"
every="${MUTATION_EVERY:-1}"
case "$every" in
  1) sample=() ;;
  2) sample=('*__mutmut_*[02468]') ;;
  5) sample=('*__mutmut_*[05]') ;;
  10) sample=('*__mutmut_*0') ;;
  *) echo "MUTATION_EVERY must be 1, 2, 5 or 10, got '$every'" >&2; exit 2 ;;
esac

# name | module to mutate | its fast unit tests | tests left out (pytest -k), the slow closed loops
modules=(
  "model|spacecraft_nodes/core/model.py|tests/core/test_model.py tests/core/test_plant_loop.py"
  "control|spacecraft_nodes/core/control.py|tests/core/test_control.py tests/core/test_model.py tests/core/test_plant_loop.py tests/core/test_loop.py"
  "detector|spacecraft_nodes/core/detector.py|tests/core/test_detector.py"
  "uio|spacecraft_nodes/fault_diagnosis/core/uio.py|tests/fault_diagnosis/core/test_uio.py tests/fault_diagnosis/core/test_stream.py|not ten_fault_free_minutes and not partial_hypothesis_leaves and not known_initial_state"
  "secure_estimator|spacecraft_nodes/secure_estimation/core/secure_estimator.py|tests/secure_estimation/core/test_secure_estimator.py tests/secure_estimation/core/test_secure_estimator_generic.py tests/secure_estimation/core/test_stream.py"
  "chua|spacecraft_nodes/encoding/core/chua.py|tests/encoding/core/test_chua.py"
  "encoding|spacecraft_nodes/encoding/core/encoding.py|tests/encoding/core/test_encoding.py"
  "link|spacecraft_nodes/core/link.py|tests/core/test_link.py tests/core/test_plant_loop.py"
)

"$py" -c 'import mutmut' 2>/dev/null || { echo "mutmut is not installed: run scripts/setup.sh" >&2; exit 2; }
wanted=("$@")
mkdir -p "$out"
summary=()
for entry in "${modules[@]}"; do
  IFS='|' read -r name path tests deselect <<<"$entry"
  if [ ${#wanted[@]} -gt 0 ] && [[ ! " ${wanted[*]} " == *" $name "* ]]; then
    continue
  fi
  work="$out/$name"
  rm -rf "$work"
  mkdir -p "$work"
  # a scratch copy: mutmut writes mutants/ and its config beside the code
  (cd "$here" && tar cf - --exclude=.venv --exclude=.git --exclude=out --exclude='__pycache__' \
      --exclude=mutants --exclude=bags --exclude=sweeps . ) | (cd "$work" && tar xf -)
  {
    echo
    echo "[mutmut]"
    echo "source_paths = spacecraft_nodes"
    echo "only_mutate = $path"
    echo "also_copy ="
    echo "    msg_schemas"
    echo "pytest_add_cli_args ="
    for a in -p no:randomly -p no:cacheprovider -q; do echo "    $a"; done
    if [ -n "$deselect" ]; then echo "    -k"; echo "    $deselect"; fi
    echo "pytest_add_cli_args_test_selection ="
    for t in $tests; do echo "    $t"; done
  } >>"$work/setup.cfg"
  echo "== $name: mutating $path against $tests${deselect:+ (-k '$deselect')}${sample:+, every $every-th mutant}" >&2
  (cd "$work" && "$py" -m mutmut run --max-children "$children" "${sample[@]}" >"$work/run.log" 2>&1) || true
  (cd "$work" && "$py" -m mutmut export-cicd-stats >/dev/null 2>&1 && cp mutants/mutmut-cicd-stats.json stats.json) || true
  (cd "$work" && "$py" -m mutmut results >"$work/survivors_names.txt" 2>&1) || true
  : >"$work/survivors.txt"
  while read -r mutant _status; do
    mutant="${mutant%:}"
    [ -n "$mutant" ] || continue
    (cd "$work" && "$py" -m mutmut show "$mutant" >>"$work/survivors.txt" 2>&1) || true
  done < <(grep -E ': (survived|no tests)$' "$work/survivors_names.txt" | sed 's/^ *//')
  line=$("$py" - "$work/stats.json" "$name" <<'EOF'
import json, sys
try:
    s = json.load(open(sys.argv[1]))
except OSError:
    print(f'{sys.argv[2]:18s} no result (see run.log)')
    sys.exit()
killed = s.get('killed', 0) + s.get('timeout', 0) + s.get('segfault', 0)
survived = s.get('survived', 0)
total = killed + survived
score = 100.0 * killed / total if total else float('nan')
print(f'{sys.argv[2]:18s} {killed:4d} killed {survived:4d} survived '
      f'{s.get("no_tests", 0):4d} untested  score {score:5.1f} %')
EOF
)
  echo "$line" >&2
  summary+=("$line")
done
echo "== mutation score per module (killed / (killed + survived))"
printf '%s\n' "${summary[@]}"
