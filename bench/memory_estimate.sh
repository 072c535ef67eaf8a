#!/usr/bin/env bash
# The job memory estimate (core/run/memory_estimate.h) against the peak resident set of the job it
# estimates (issue 15), for the scenes of bench/specs/memory/ (or the specs given).
#
#   bench/memory_estimate.sh [OUT_DIR [SPEC...]]     (DEMD=0: skip the demd run cross-check)
#
# Per scene: dem_memory_bench runs the job in-process through RunJobToFile, checkpointing at every
# phase change, and reads VmRSS just before it (the baseline) and VmHWM after it; then `demd run`
# runs the same spec under /usr/bin/time -v, and `demd run` of the spec made invalid (fill 0.99,
# refused after parsing) gives demd's own baseline. Needs build/ (scripts/build). One JSON line per
# run in OUT_DIR/runs.jsonl, and a markdown table on stdout.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/dem_memory_estimate}
shift || true
specs=("$@")
[ ${#specs[@]} -gt 0 ] || specs=(bench/specs/memory/*.json)
bench=build/bench/dem_memory_bench
demd=build/server/demd
[ -x "$bench" ] && [ -x "$demd" ] || { echo "build first: scripts/build" >&2; exit 1; }
mkdir -p "$out"
: >"$out/runs.jsonl"

peak_kb() { sed -n 's/.*Maximum resident set size (kbytes): //p' "$1"; }

echo "| scene | bed / wall particles | threads | estimate | baseline | peak RSS | peak - baseline | estimate / (peak - baseline) | demd run: baseline, peak, peak - baseline (ratio) | peak in |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
for spec in "${specs[@]}"; do
  name=$(basename "$spec" .json)
  if ! line=$("$bench" --spec "$spec" --run "$out/$name.bench.h5" \
                --checkpoint "$out/$name.bench.ckpt" 2>"$out/$name.bench.log"); then
    echo "| $name | job failed: $(tail -n 1 "$out/$name.bench.log" | cut -c1-160) |"
    continue
  fi
  demd_cell="-"
  if [ "${DEMD:-1}" != 0 ]; then
    /usr/bin/time -v "$demd" run --spec "$spec" --out "$out/$name.demd.h5" \
      --checkpoint "$out/$name.demd.ckpt" >"$out/$name.demd.log" 2>"$out/$name.demd.time"
    python3 -c 'import json,sys; s=json.load(open(sys.argv[1])); s["fill"]=0.99; json.dump(s, open(sys.argv[2],"w"))' \
      "$spec" "$out/$name.invalid.json"
    /usr/bin/time -v "$demd" run --spec "$out/$name.invalid.json" --out "$out/$name.invalid.h5" \
      >/dev/null 2>"$out/$name.invalid.time" || true
    demd_peak=$(peak_kb "$out/$name.demd.time")
    demd_base=$(peak_kb "$out/$name.invalid.time")
    line="${line%\}}, \"demd_peak_rss_bytes\": $((demd_peak * 1024)), \"demd_baseline_rss_bytes\": $((demd_base * 1024))}"
  fi
  echo "$line" >>"$out/runs.jsonl"
  python3 - "$line" "$name" <<'EOF'
import json, sys
r = json.loads(sys.argv[1])
mb = lambda b: f"{b / 1e6:.1f} MB"
growth = r["peak_minus_baseline_bytes"]
cells = [sys.argv[2], f'{r["bed_particles"]:,} / {r["wall_particles"]:,}', str(r["threads"]),
         mb(r["estimate_bytes"]), mb(r["baseline_rss_bytes"]), mb(r["peak_rss_bytes"]), mb(growth),
         f'{r["estimate_bytes"] / growth:.2f}']
if "demd_peak_rss_bytes" in r:
    g = r["demd_peak_rss_bytes"] - r["demd_baseline_rss_bytes"]
    cells.append(f'{mb(r["demd_baseline_rss_bytes"])}, {mb(r["demd_peak_rss_bytes"])}, {mb(g)} '
                 f'({r["estimate_bytes"] / g:.2f})')
else:
    cells.append("-")
stages = r["stage_peak_minus_baseline_bytes"]
cells.append(max(stages, key=stages.get))  # the stage whose sampled resident set was largest
print("| " + " | ".join(cells) + " |")
EOF
done
