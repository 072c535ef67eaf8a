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
# then bench/bed_rotation.py on each final state, and on any result files given as arguments.
# Usage: bench/smooth_wall_slip.sh [WORK_DIR] [RESULT.h5 ...]   (a run whose output exists is kept)
# Cost on 2 busy cores: about 5 + 5 + 5 + 6 + 10 + 16 min.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$root/build/smooth-wall-slip}
shift || true
demd=${DEMD:-$root/build/server/demd}
peers=$root/../shared/peers/lammps
mkdir -p "$work"
cd "$work"

spec() {  # NAME ROUGHNESS FIDELITY SAMPLE_REV
  echo "{\"fill\":0.2,\"rpm\":15,\"d\":0.004,\"roughness\":$2,\"fidelity\":\"FIDELITY_$3\",\"seed\":\"1\"," \
    "\"threads\":1,\"warmupRevolutions\":0.5,\"sampleRevolutions\":$4," \
    "\"outputs\":{\"meanFields\":true,\"frameInterval\":0.25}}" > "$1.json"
}
run() {  # NAME [demd run flags]
  local name=$1
  shift
  [ -f "$name.h5" ] || "$demd" run --spec "$name.json" --out "$name.h5" --events "$name.events" "$@" > "$name.log" 2>&1
}

spec fast 0 FAST 3
run fast
spec balanced 0 BALANCED 1
run balanced
spec rough 0.004 FAST 3
run rough
spec stiff 0 FAST 0.5
sed -i 's/"fidelity":"FIDELITY_FAST"/"collisionTime":2e-5,"dtFraction":10/' stiff.json
run stiff
spec corotate 0 FAST 3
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

for name in fast corotate balanced stiff rough; do
  grep -o "angle of repose.*centre" "$name.log" | sed "s/^/$name: /"
done
/usr/bin/python3 "$root/bench/bed_rotation.py" fast.h5 corotate.h5 balanced.h5 stiff.h5 rough.h5 lammps.data "$@"
