#!/usr/bin/env bash
# Every bench script's --smoke (CONTRIBUTING.md: every bench script takes --smoke): the same
# code at tiny sizes, each in about a minute or less. Prints each script's wall time, then a
# summary; exit 1 if one failed.
#
#   bash tools/bench_smoke.sh [NAME ...]       (NAME: a script of bench/, e.g. gym_steps.py)
#
# IRL_BIN       the irl binary (default target/ci/irl)
# IRL_MUJOCO_BIN  the binary for the MuJoCo tasks' scripts (default IRL_BIN; it must have been
#               built with --features mujoco, or those scripts are skipped)
# PYTHON        the interpreter (default target/py-venv/bin/python, CI's venv: numpy, scipy,
#               gymnasium[mujoco], mujoco, pytest, ray[tune] and the irl package)
# PEERS_PYTHON  an interpreter with the peers (torch, stable-baselines3, imitation, seals,
#               safetensors) for the scripts whose needs PYTHON lacks (default: none)
# BENCH_SMOKE_STRICT=1  a script skipped for what it needs is a failure
# BENCH_SMOKE_TIMEOUT   seconds per script (default 600)
#
# Nothing is installed: a script whose Python modules are in neither interpreter, or whose
# binary or tools are missing, is skipped with what it needs.
set -uo pipefail
cd "$(dirname "$0")/.."
root=$PWD
abs() { case $1 in /*) echo "$1" ;; *) echo "$root/$1" ;; esac; }
IRL_BIN=$(abs "${IRL_BIN:-target/ci/irl}")
IRL_MUJOCO_BIN=$(abs "${IRL_MUJOCO_BIN:-$IRL_BIN}")
PYTHON=$(abs "${PYTHON:-target/py-venv/bin/python}")
PEERS_PYTHON=${PEERS_PYTHON:+$(abs "$PEERS_PYTHON")}
timeout_s=${BENCH_SMOKE_TIMEOUT:-600}
only=" $* "
for n in "$@"; do
    [ -f "bench/$n" ] || { echo "bench_smoke: no script bench/$n" >&2; exit 2; }
done
logs=$(mktemp -d)
trap 'rm -rf "$logs"' EXIT
summary=()
failed=0

missing_modules() {  # missing_modules PY MOD... : prints the modules PY cannot import
    [ -x "$1" ] || { shift; echo "$*"; return; }
    "$1" -c 'import importlib.util, sys
print(" ".join(m for m in sys.argv[1:] if importlib.util.find_spec(m) is None))' "${@:2}" 2>/dev/null \
        || { shift; echo "$*"; }
}

has_mujoco() {  # the binary lists the MuJoCo tasks when asked for an unknown environment
    local out
    [ -x "$1" ] || return 1
    out=$("$1" simulate --env none --state x --actions x --out x 2>&1)
    [[ $out == *known:*Hopper-v5* ]]
}

# smoke NAME "MODULES" "NEEDS" ARG... — run ARG... ({py}: the chosen interpreter). NEEDS: commands
# on PATH, or `irl-mujoco` (IRL_MUJOCO_BIN has the MuJoCo tasks).
smoke() {
    local name=$1 mods=$2 needs=$3 why="" py="" miss n
    shift 3
    [ "$only" = "  " ] || [[ $only == *" $name "* ]] || return 0
    for n in $needs; do
        if [ "$n" = irl-mujoco ]; then
            has_mujoco "$IRL_MUJOCO_BIN" || why+="irl built with --features mujoco (IRL_MUJOCO_BIN); "
        elif [ "${n:0:1}" = / ]; then
            [ -x "$n" ] || why+="$n; "
        else
            command -v "$n" > /dev/null || why+="$n; "
        fi
    done
    if [ -n "$mods" ]; then
        miss=$(missing_modules "$PYTHON" $mods)
        if [ -z "$miss" ]; then
            py=$PYTHON
        elif [ -n "$PEERS_PYTHON" ] && [ -z "$(missing_modules "$PEERS_PYTHON" $mods)" ]; then
            py=$PEERS_PYTHON
        else
            why+="python modules $mods; $PYTHON lacks $miss"
            [ -z "$PEERS_PYTHON" ] || why+=", $PEERS_PYTHON lacks $(missing_modules "$PEERS_PYTHON" $mods)"
            why+="; "
        fi
    fi
    if [ -n "$why" ]; then
        summary+=("skip  $name: needs ${why%; }")
        echo "== $name: skipped, needs ${why%; }" >&2
        [ "${BENCH_SMOKE_STRICT:-}" != 1 ] || failed=1
        return 0
    fi
    local args=("${@//\{py\}/$py}") log="$logs/$name.log" t0 t1 rc secs
    echo "== $name: ${args[*]}" >&2
    t0=$(date +%s.%N)
    timeout "$timeout_s" "${args[@]}" > "$log" 2>&1
    rc=$?
    t1=$(date +%s.%N)
    secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", b - a }')
    if [ "$rc" = 0 ]; then
        summary+=("ok    $name: ${secs} s${py:+ ($py)}")
        echo "   ok, ${secs} s" >&2
    else
        failed=1
        summary+=("FAIL  $name: exit $rc after ${secs} s${py:+ ($py)}")
        echo "   FAILED (exit $rc$([ "$rc" = 124 ] && echo ", timed out after $timeout_s s"), ${secs} s); the last lines:" >&2
        tail -n 40 "$log" | sed 's/^/   | /' >&2
    fi
}

irl=$IRL_BIN
# Tabular learners (stdlib, numpy), the Python package, the simulators.
smoke tabular_defaults.py "numpy" "" {py} bench/tabular_defaults.py --smoke --irl "$irl"
smoke setting_ab.py "json" "" {py} bench/setting_ab.py --smoke --key learner_decay --values 1,0.5 --irl "$irl"
smoke deep_maxent_table.py "json" "" {py} bench/deep_maxent_table.py --smoke --irl "$irl"
smoke evd_vs_demos.py "json" "" {py} bench/evd_vs_demos.py --smoke --irl "$irl"
smoke python_package.py "irl numpy gymnasium" "" {py} bench/python_package.py --smoke
smoke gym_steps.py "numpy gymnasium" "cargo" {py} bench/gym_steps.py --smoke
smoke fuzz_readers.sh "" "cargo" bash bench/fuzz_readers.sh --smoke
# Policies judged in Gymnasium from their files (safetensors).
smoke imitation_table.py "numpy gymnasium safetensors" "" {py} bench/imitation_table.py --smoke --irl "$irl"
smoke offpolicy_table.py "numpy gymnasium safetensors" "" {py} bench/offpolicy_table.py --smoke --irl "$irl"
smoke rl_table.sh "numpy gymnasium safetensors" "/usr/bin/time bc" \
    env "PY={py}" "IRL=$irl" bash bench/rl_table.sh --smoke
# The peers: imitation, torch, Stable-Baselines3.
smoke learn_vs_imitation.py "numpy imitation" "" {py} bench/learn_vs_imitation.py --smoke --irl "$irl"
smoke plan_vs_imitation.py "numpy imitation" "/usr/bin/time" {py} bench/plan_vs_imitation.py --smoke --irl "$irl"
smoke imitation_peer.py "numpy torch imitation seals stable_baselines3 gymnasium" "" \
    {py} bench/imitation_peer.py --smoke
smoke nn_vs_torch.py "torch" "" {py} bench/nn_vs_torch.py --smoke
smoke rl_vs_sb3.py "numpy torch stable_baselines3 gymnasium safetensors" "" \
    {py} bench/rl_vs_sb3.py --smoke --irl "$irl" --eval-python {py}
smoke mujoco_rl.py "numpy torch stable_baselines3 gymnasium mujoco safetensors" "irl-mujoco" \
    {py} bench/mujoco_rl.py --smoke --irl "$IRL_MUJOCO_BIN"
smoke sac_vs_sb3.py "torch stable_baselines3 gymnasium mujoco" "irl-mujoco" \
    {py} bench/sac_vs_sb3.py --smoke --irl "$IRL_MUJOCO_BIN"

# Every script of bench/ has its line above.
for f in bench/*.py bench/*.sh; do
    grep -q "^smoke $(basename "$f") " "$0" || { failed=1; summary+=("FAIL  $(basename "$f"): not in tools/bench_smoke.sh"); }
done
echo "== bench smoke summary" >&2
printf '%s\n' "${summary[@]}" >&2
exit $failed
