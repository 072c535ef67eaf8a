#!/bin/bash
# Issue 6 item 3: a long run of bench-4mm (default 20 revolutions at the fast preset, 1 thread) whose
# kinetic energy must stay bounded and whose particles must all stay inside the tumbler. The
# kinetic energy is read from demd run's once-a-second progress lines; the farthest particle centre
# and the largest energy over every guard check (200 steps) from the result's /summary.
#   bench/long_run.sh [SPEC] [WORKDIR]      (SPEC default bench/specs/bench-4mm-20rev-fast.json)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
SPEC=${1:-$ROOT/bench/specs/bench-4mm-20rev-fast.json}
WORK=${2:-$ROOT/build/long_run}
DEMD=${DEMD:-$ROOT/build/server/demd}
mkdir -p "$WORK"
"$DEMD" run --spec "$SPEC" --out "$WORK/long.h5" > "$WORK/long.log" 2>&1
/usr/bin/python3 "$ROOT/bench/long_run_report.py" "$WORK/long.h5" "$WORK/long.log" "$WORK/energy.png"
