#!/usr/bin/env bash
# Run a benchmark and record what it was measured on, beside its results file:
#
#   bash tools/bench_record.sh [--stdout] OUT COMMAND [ARG...]
#
# --stdout: COMMAND's standard output is the result; it goes to OUT.tmp, renamed to OUT when
# COMMAND succeeds. Without it COMMAND writes OUT itself (its --out/--json).
# Then writes OUT.meta.json: the irl commit (and whether the tree had uncommitted changes), the
# date, the CPU, the core count, the load average before the run, the other processes that
# were using a core then, the command and its wall time. tools/docs_tables.py prints it under
# the table, so a timing always says what it was measured at and beside what.
set -euo pipefail
cd "$(dirname "$0")/.."
stdout=0
if [ "${1:-}" = --stdout ]; then stdout=1; shift; fi
[ $# -ge 2 ] || { echo "usage: bench_record.sh [--stdout] OUT COMMAND [ARG...]" >&2; exit 2; }
out=$1; shift
commit=$(git rev-parse HEAD 2>/dev/null || echo unknown)
dirty=false
[ -z "$(git status --porcelain --untracked-files=no -- crates python tools bench/*.py bench/*.sh 2>/dev/null)" ] || dirty=true
load=$(cut -d' ' -f1-3 /proc/loadavg)
# Processes over 20% of a core just now (ps' %CPU is over the process's life; top's is now).
busy=$(top -b -n 2 -d 1 2>/dev/null | awk '/^top -/{n++} n==2 && $1 ~ /^[0-9]+$/ && $9+0 > 20 {print $12}' | sort | uniq -c \
       | awk '{printf "%s%s×%s", sep, $2, $1; sep=", "}' || true)
start=$(date -u +%Y-%m-%dT%H:%M:%SZ)
t0=$(date +%s.%N)
if [ $stdout = 1 ]; then
    "$@" > "$out.tmp"
    mv "$out.tmp" "$out"
else
    "$@"
fi
wall=$(echo "$(date +%s.%N) - $t0" | bc)
python3 - "$out.meta.json" "$commit" "$dirty" "$start" "$load" "$busy" "$wall" "$@" <<'PY'
import json, os, platform, sys
path, commit, dirty, start, load, busy, wall, *cmd = sys.argv[1:]
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), platform.processor())
meta = dict(commit=commit, uncommitted_changes=dirty == "true", date=start, cpu=cpu,
            cores=os.cpu_count(), load_before=load, busy_before=busy or "none",
            command=" ".join(cmd), wall_s=round(float(wall), 1))
tmp = path + ".tmp"
with open(tmp, "w") as f:
    json.dump(meta, f, indent=1, ensure_ascii=False)
    f.write("\n")
os.replace(tmp, path)
PY
