#!/usr/bin/env bash
# Does a 20% bed follow a smooth wall? (docs/paper.md, "20% fill"). On paper-2mm the smooth 20% job
# gave a 24 deg heap, a surface speed 1/6 of the rough wall's and no recirculation; this script
# asks, on the cheaper 4 mm version of the scene (5,132 particles, 20%, 15 rpm, smooth), whether
# that is the engine, the fast preset, the start, or the contact law itself:
#   fast      our fast preset (tc = 5e-4 s, tc/10), 0.5 + 3 revolutions
#   corotate  the same, but at the end of settling every particle is given the wall's solid-body
#             rotation (v = omega x r, w = omega), by editing the checkpoint and resuming
#   balanced  the physical collision time (tc = 1e-4 s, tc/10), 0.5 + 1 revolutions
#   stiff     tc = 2e-5 s, tc/10, 0.5 + 0.5 revolutions: about the paper's quoted constant
#             k_n = 7.32e4 N/m, which gives tc = 1.9e-5 s for a pair of 2 mm particles
#   rough     the fast preset with a 4 mm rough wall, the control that is carried
#   lammps    LAMMPS with the same law at the fast preset's tc and dt (the peer's tumbler.in with
#             tc = 5e-4 s, dt = tc/10), its wall turning from the start: 1 s + 8 s
#   granular  the same law through LAMMPS's pair granular (and wall/gran/region granular), 1 rank,
#             1 s + 6 s, printing the bed's rotation over the wall's every 0.1 s: the control for
#   rolling-M pair granular with a rolling resistance added on pairs and wall (rolling sds,
#             k_roll = k_t, no damping, mu_roll = M), for M in MU_ROLL (default "0.05 0.2")
# then bench/bed_rotation.py on each final state, and on any result files given as arguments.
# Usage: bench/smooth_wall_slip.sh [WORK_DIR] [RESULT.h5 ...]   (a run whose output exists is kept)
# Cost on 2 busy cores: about 5 + 5 + 5 + 6 + 10 + 16 min, and 5 min per pair granular run.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$root/build/smooth-wall-slip}
shift || true
demd=${DEMD:-$root/build/server/demd}
peers=$root/../shared/peers/lammps
mkdir -p "$work"
cd "$work"

spec() {  # NAME ROUGHNESS NUMERICS SAMPLE_REV   (NUMERICS: JSON members, e.g. "fidelity":"FIDELITY_FAST")
  echo "{\"fill\":0.2,\"rpm\":15,\"d\":0.004,\"roughness\":$2,$3,\"seed\":\"1\"," \
    "\"threads\":1,\"warmupRevolutions\":0.5,\"sampleRevolutions\":$4," \
    "\"outputs\":{\"meanFields\":true,\"frameInterval\":0.25}}" > "$1.json"
}
run() {  # NAME [demd run flags]
  local name=$1
  shift
  [ -f "$name.h5" ] || "$demd" run --spec "$name.json" --out "$name.h5" --events "$name.events" "$@" > "$name.log" 2>&1
}

spec fast 0 '"fidelity":"FIDELITY_FAST"' 3
run fast
spec balanced 0 '"fidelity":"FIDELITY_BALANCED"' 1
run balanced
spec rough 0.004 '"fidelity":"FIDELITY_FAST"' 3
run rough
spec stiff 0 '"collisionTime":2e-5,"dtFraction":10' 0.5
run stiff
spec corotate 0 '"fidelity":"FIDELITY_FAST"' 3
if [ ! -f corotate.h5 ]; then
  rm -f corotate_ck.h5
  # Stop at the first checkpoint after settling (the phase change writes one), then edit it.
  "$demd" run --spec corotate.json --out corotate.h5 --checkpoint corotate_ck.h5 --checkpoint-interval 10h \
    --events corotate.events > corotate.log 2>&1 &
  pid=$!
  for _ in $(seq 600); do grep -q "warmup " corotate.log && break; sleep 0.5; done
  kill -TERM "$pid"
  wait "$pid" || [ $? = 75 ]
  /usr/bin/python3 - << 'EOF'
import h5py, numpy as np
omega = 15 * 2 * np.pi / 60
with h5py.File("corotate_ck.h5", "r+") as h:
    p = h["state/world/particles"]
    x = p["x"][:]
    p["v"][...] = np.cross(np.array([omega, 0.0, 0.0]), x)
    w = np.zeros_like(x)
    w[:, 0] = omega
    p["w"][...] = w
EOF
  "$demd" run --spec corotate.json --out corotate.h5 --checkpoint corotate_ck.h5 --checkpoint-interval 10h \
    --events corotate.events >> corotate.log 2>&1
fi

if [ ! -f lammps.data ]; then
  "$root/scripts/install-deps" --with-lammps
  sed -e 's/^variable tc     equal 1e-4/variable tc     equal 5e-4/' \
    -e 's#^variable dt     equal ${tc}/50#variable dt     equal ${tc}/10#' "$peers/tumbler.in" > lammps.in
  grep -q "equal 5e-4" lammps.in || { echo "tumbler.in changed: tc not set" >&2; exit 1; }
  mpirun --allow-run-as-root -np 2 lmp -in lammps.in -var d 0.004 -var fill 0.2 -var nsettle 20000 \
    -var nrun 160000 -var dataout lammps.data -log lammps.log > /dev/null
fi

# pair granular: the law of tumbler.in (hooke, damping m_eff gamma_n v_n, tangential spring k_t
# with no damping, Coulomb mu), with or without a rolling resistance; thermo adds the bed's
# solid-body rotation (sum m (y v_z - z v_y) / sum m (y^2 + z^2)).
law='hooke ${kn} ${gamman} tangential linear_history ${kt} 0.0 ${mu} damping mass_velocity'
granular_in() {  # EXTRA_LAW_WORDS
  sed -e 's/^processors      2 1 1/processors      1 1 1/' -e 's/^thermo          5000/thermo          2000/' \
    -e "s|^pair_style      gran/hooke/history.*|pair_style      granular|" \
    -e "s|^pair_coeff      \* \*.*|pair_coeff      * * $law$1|" \
    -e "s|^fix             wall all wall/gran/region hooke/history.*|fix             wall all wall/gran/region granular $law$1 region shell|" \
    -e 's|^thermo_style    custom step atoms ke$|variable lx atom mass*(y*vz-z*vy)\nvariable ix atom mass*(y*y+z*z)\ncompute lx all reduce sum v_lx\ncompute ix all reduce sum v_ix\nvariable wbed equal c_lx/c_ix\nthermo_style    custom step atoms ke v_wbed|' \
    lammps.in
}
lammps_granular() {  # NAME EXTRA_LAW_WORDS [lmp -var pairs]
  local name=$1 extra=$2
  shift 2
  [ -f "$name.data" ] && return
  granular_in "$extra" > "$name.in"
  grep -q "^thermo_style    custom step atoms ke v_wbed" "$name.in" || { echo "tumbler.in changed" >&2; exit 1; }
  mpirun --allow-run-as-root -np 1 lmp -in "$name.in" -var d 0.004 -var fill 0.2 -var nsettle 20000 \
    -var nrun 120000 -var dataout "$name.data" -log "$name.log" "$@" > /dev/null
}
lammps_granular granular ""
rolling=()
for mu_roll in ${MU_ROLL:-0.05 0.2}; do
  lammps_granular "rolling-$mu_roll" ' rolling sds ${kt} 0.0 ${mur}' -var mur "$mu_roll"
  rolling+=("rolling-$mu_roll")
done
# The bed's rotation over the wall's from the thermo lines after 2 s: mean, and its range.
for name in granular "${rolling[@]}"; do
  awk -v name="$name" -v w=1.5707963 'NF == 4 && $1 ~ /^[0-9]+$/ && $2 ~ /^[0-9]+$/ && $1 * 5e-5 >= 2 {
      r = $4 / w; s += r; n++; if (n == 1 || r < lo) lo = r; if (n == 1 || r > hi) hi = r }
    END { printf "%s: bed / wall over %.1f s after 2 s: mean %.2f, from %.2f to %.2f\n", name, n * 0.1, s / n, lo, hi }' "$name.log"
done

for name in fast corotate balanced stiff rough; do
  grep -o "angle of repose.*centre" "$name.log" | sed "s/^/$name: /"
done
/usr/bin/python3 "$root/bench/bed_rotation.py" fast.h5 corotate.h5 balanced.h5 stiff.h5 rough.h5 lammps.data granular.data "${rolling[@]/%/.data}" "$@"
