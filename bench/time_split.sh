#!/usr/bin/env bash
# Where a job's time goes, per preset (issue 19, item 4): bench-4mm (fill 0.3, d 4 mm, 15 rpm;
# smooth, or rough with ROUGHNESS) in `demd run` under `perf record`, at the reference, balanced
# and fast presets, each from rest to its result (settling, a short warm-up, sampling), then
# bench/time_split.py sums the samples by role: pair loop, list build, walls, integration,
# analysis, waiting. Each job's log line with its list builds (every how many steps, the skin at
# the end) and throughput follows its split.
#
# Usage: bench/time_split.sh [WORK_DIR]  (env: DEMD, default build/server/demd; THREADS, default 2;
#        ROUGHNESS in m, default 0; PRESETS, default "fast balanced reference"; REV_FAST, the fast
#        job's sampled revolutions, default 0.5: balanced samples a fifth of it and reference a
#        twenty-fifth, so that each job takes about as many steps)
# Needs perf (Debian linux-perf) with access to the CPU's counters or its timer.
set -euo pipefail
shopt -s inherit_errexit
root=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$root/build/time_split}
demd=${DEMD:-$root/build/server/demd}
threads=${THREADS:-2}
roughness=${ROUGHNESS:-0}
rev_fast=${REV_FAST:-0.5}
mkdir -p "$work"
command -v perf > /dev/null || { echo "perf is not installed (apt-get install linux-perf)" >&2; exit 2; }
[ -x "$demd" ] || { echo "no demd at $demd" >&2; exit 2; }
for preset in ${PRESETS:-fast balanced reference}; do
  case $preset in
    fast) rev=$rev_fast ;;
    balanced) rev=$(python3 -c "print($rev_fast / 5)") ;;
    reference) rev=$(python3 -c "print($rev_fast / 25)") ;;
    *) echo "unknown preset $preset" >&2; exit 2 ;;
  esac
  upper=$(echo "$preset" | tr a-z A-Z)
  cat > "$work/$preset.json" <<JSON
{"fill": 0.3, "roughness": $roughness, "rpm": 15, "d": 0.004, "warmupRevolutions": 0.05,
 "sampleRevolutions": $rev, "threads": $threads, "name": "time-split-$preset",
 "fidelity": "FIDELITY_$upper", "outputs": {"band": false}}
JSON
  perf record -q -F 499 -o "$work/$preset.perf" "$demd" run --spec "$work/$preset.json" \
    --out "$work/$preset.h5" > "$work/$preset.log" 2>&1
  perf report -q -i "$work/$preset.perf" --stdio --no-children --sort dso,symbol \
    > "$work/$preset.report" 2> /dev/null
  python3 "$root/bench/time_split.py" "$work/$preset.report" "$preset"
  grep -h "dem job: done" "$work/$preset.log" | sed 's/^.*dem job: /  /'
done
