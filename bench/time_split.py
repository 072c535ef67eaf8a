#!/usr/bin/env python3
"""Where a job's time goes (issue 19, item 4): reads `perf report --stdio --no-children --sort
dso,symbol` of a `demd run` and sums the samples by role of the engine.

Usage: bench/time_split.py REPORT.txt [LABEL]   (prints one JSON line: percent per role)

The roles follow core/: the pair loop (PairForceCompute and the contact law), the list build
(NeighborList, CellGrid, World::Rebuild, the walls' candidate lists and the re-sort), the walls
(their AddForces), integration (KickDrift, KickRange), analysis (core/analysis and the run's
sampling), waiting (libgomp, the kernel, FlagWait: threads waiting for each other or descheduled)
and the rest. The wall and integration loops are kept out of line for this (see walls.h).
"""
import json
import re
import sys

# Matched against the symbol's start (a signature's parameter types name other classes).
ROLES = [
    ("pair loop", re.compile(r"dem::(PairForceCompute|LinearSpringDashpot|World::ComputeForces)")),
    ("walls", re.compile(r"dem::\w*Wall\w*::AddForces|dem::ApplyWallContact")),
    ("integration", re.compile(r"dem::VelocityVerlet::")),
    ("list build", re.compile(r"dem::(NeighborList::|CellGrid::|FindHistory|World::Rebuild"
                              r"|RoughWallContacts::(Build|NeedsRebuild)|SmoothSphereWall::Select"
                              r"|Particles::Permute|PermuteVector|RoughWall::ForEachWithin)")),
    ("analysis", re.compile(r"dem::\w*(Recirculation|MeanField|Band|Trajector|Surface|Repose|Flowing"
                            r"|Streamwise|WallLine|WallProfile|Slip|Topograph|KineticEnergy"
                            r"|StabilityGuard|Sampler|Observabl|Field)")),
    ("set-up", re.compile(r"dem::\w*(PlaceBed|RoughWallCentres|Relax|WallHole|BuildScene|Collision"
                          r"|Probe)")),
    ("waiting", re.compile(r"^(libgomp|\[kernel|libc\S* (syscall|__sched))|^\S+ dem::(AwaitFlag|FlagWait)")),
]


def main():
    path = sys.argv[1]
    label = sys.argv[2] if len(sys.argv) > 2 else path
    totals = {name: 0.0 for name, _ in ROLES}
    totals["other"] = 0.0
    others = {}
    line_re = re.compile(r"^\s+([0-9.]+)%\s+(\S+)\s+\[[.k]\]\s+(.*)$")
    with open(path, errors="replace") as f:
        for line in f:
            m = line_re.match(line)
            if not m:
                continue
            pct, dso, sym = float(m.group(1)), m.group(2), m.group(3).strip()
            for name, pattern in ROLES:
                target = dso + " " + sym if name == "waiting" else sym
                if pattern.match(target):
                    totals[name] += pct
                    break
            else:
                totals["other"] += pct
                others[sym[:60]] = others.get(sym[:60], 0.0) + pct
    top = sorted(others.items(), key=lambda kv: -kv[1])[:5]
    out = {"job": label}
    out.update({k: round(v, 1) for k, v in totals.items()})
    out["largest other"] = [[s, round(p, 1)] for s, p in top]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
