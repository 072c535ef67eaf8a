#!/usr/bin/env bash
# Does the rough wall hold (issue 18 item 0)? paper-2mm (R 7 cm, d 2 mm, 30%, 15 rpm) on rough
# walls of d_w from d/4 to 3d at one preset: each job settles and turns for WARMUP_REV
# revolutions, then samples a sliver; the table gives the widest hole of the wall layer against
# the smallest bed particle, how many bed particles ended behind the layer (held by the backing
# shell), the farthest centre over the run, and whether the job ended well.
#
#   bench/rough_wall_hold.sh BUILD [PRESET] [WARMUP_REV] [DW_MM...]
#     PRESET FIDELITY_FAST (default) | FIDELITY_BALANCED | FIDELITY_REFERENCE
#     WARMUP_REV 0.25 (default); DW_MM 0.5 1 2 4 6 (default)
set -euo pipefail
build=${1:?usage: rough_wall_hold.sh BUILD [PRESET] [WARMUP_REV] [DW_MM...]}
preset=${2:-FIDELITY_FAST}
warmup=${3:-0.25}
shift $(($# < 3 ? $# : 3))
dws=("$@")
[ ${#dws[@]} -gt 0 ] || dws=(0.5 1 2 4 6)
demd=$build/server/demd
out=$(mktemp -d /tmp/rough_wall_hold.XXXXXX)
printf '| d_w | wall spheres | widest hole | smallest bed particle | behind the layer | farthest centre | shell | run | wall time |\n'
printf '| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n'
for dw in "${dws[@]}"; do
  dw_m=$(/usr/bin/python3 -c "print($dw / 1000)")
  cat >"$out/spec-$dw.json" <<JSON
{"fill": 0.3, "roughness": $dw_m, "rpm": 15, "d": 0.002, "seed": 21, "fidelity": "$preset",
 "threads": 2, "warmupRevolutions": $warmup, "sampleRevolutions": 0.01,
 "outputs": {"meanFields": false, "recirculation": false, "band": false}}
JSON
  t0=$(date +%s)
  if "$demd" run --spec "$out/spec-$dw.json" --out "$out/r-$dw.h5" >"$out/log-$dw" 2>&1; then
    ok=ok
  else
    ok="failed: $(grep -o 'unstable run.*\|escaped.*' "$out/log-$dw" | head -1)"
  fi
  t1=$(date +%s)
  if [ -f "$out/r-$dw.h5" ]; then
    /usr/bin/python3 - "$out/r-$dw.h5" "$dw" "$ok" $((t1 - t0)) <<'PY'
import sys, h5py
path, dw, ok, wall = sys.argv[1:]
s = h5py.File(path, "r")["summary"].attrs
print("| %s mm | %d | %.3f mm | %.3f mm | %d | %.5f m | %.4f m | %s | %s s |" % (
    dw, s["wall_particle_count"], 1e3 * s["wall_largest_hole_m"],
    1e3 * s["bed_smallest_diameter_m"], s["particles_behind_wall"], s["max_centre_radius_m"],
    s["backing_shell_radius_m"], ok, wall))
PY
  else
    printf '| %s mm | | | | | | | %s | %s s |\n' "$dw" "$ok" $((t1 - t0))
  fi
done
echo "logs and results in $out"
