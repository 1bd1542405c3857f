#!/bin/bash
# The RL table: `irl train ALGO --env ID --steps N --seed S` with the built-in defaults, judged by
# Gymnasium running the saved file with numpy alone (tools/eval_policy_gymnasium.py, 50
# deterministic episodes). Prints return, wall-clock and CPU seconds of the whole `irl train`.
#
#   cargo build --release -p irl-cli && bench/rl_table.sh [seeds...]     (default seeds 0 1 2)
#   bench/rl_table.sh --smoke     the same runs at 2048 steps, seed 0, 2 evaluation episodes
# IRL: the binary; PY: a Python with gymnasium, numpy and safetensors. Needs /usr/bin/time, bc.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
irl=${IRL:-$root/target/release/irl}
py=${PY:-/work/venvs/gym/bin/python}
smoke=
if [ "${1:-}" = --smoke ]; then smoke=1; shift; fi
seeds=${*:-0 1 2}
episodes=50
[ -z "$smoke" ] || { seeds=0; episodes=2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '%-5s %-15s %8s %5s %10s %8s %8s\n' algo env steps seed return wall_s cpu_s
while read -r algo env steps; do
  [ -z "$smoke" ] || steps=2048
  for s in $seeds; do
    out=$tmp/$algo-$env-$s.safetensors
    t=$( { /usr/bin/time -f "%e %U %S" "$irl" --quiet train "$algo" --env "$env" --steps "$steps" --seed "$s" --out "$out" >/dev/null; } 2>&1 | tail -1)
    r=$("$py" "$root/tools/eval_policy_gymnasium.py" "$out" --episodes "$episodes" | "$py" -c "import json,sys; print(round(json.load(sys.stdin)['mean_return'], 2))")
    read -r wall user sys <<<"$t"
    printf '%-5s %-15s %8s %5s %10s %8s %8s\n' "$algo" "$env" "$steps" "$s" "$r" "$wall" "$(echo "$user + $sys" | bc)"
  done
done <<'RUNS'
ppo CartPole-v1 100000
trpo Acrobot-v1 200000
ppo MountainCar-v0 1000000
ppo Pendulum-v1 1000000
trpo CartPole-v1 100000
ppo Acrobot-v1 200000
RUNS
