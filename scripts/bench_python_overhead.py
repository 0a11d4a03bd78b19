#!/usr/bin/env python3
"""Python per-call overhead: `Model.rnea` on a 1-DoF model beside `pin.rnea` on the same URDF.

usage: python3 scripts/bench_python_overhead.py [--calls N] [--rounds R]

On one revolute joint the dynamics cost a few tens of nanoseconds, so the time per call is
the binding's overhead: argument conversion (three float64 arrays of shape (1,)), dispatch and
the new result array. The two libraries are timed in interleaved rounds (R rounds of N calls
each, `time.perf_counter_ns` around the loop, the loop's own cost not subtracted), and the
script prints the median per-call time of each and their ratio (target: flexjoint ≤ 0.8×
Pinocchio). Needs `pin` (`pip install pin`); without it only flexjoint is timed.
"""
import argparse
import statistics
import sys
import time

import numpy as np

import flexjoint as fj

URDF = """<robot name="one">
  <link name="base"/>
  <link name="arm"><inertial><origin xyz="0.2 0 0"/><mass value="1.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <joint name="j" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
</robot>
"""


def per_call_ns(f, q, v, a, calls: int) -> float:
    t0 = time.perf_counter_ns()
    for _ in range(calls):
        f(q, v, a)
    return (time.perf_counter_ns() - t0) / calls


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--calls", type=int, default=100_000)
    ap.add_argument("--rounds", type=int, default=15)
    args = ap.parse_args()
    if args.calls < 1 or args.rounds < 1:
        print("--calls and --rounds must be at least 1", file=sys.stderr)
        return 2
    m = fj.Model.from_urdf_string(URDF)
    q, v, a = np.array([0.3]), np.array([0.5]), np.array([-0.2])
    entries = {"flexjoint Model.rnea": m.rnea}
    try:
        import pinocchio as pin

        pm = pin.buildModelFromXML(URDF)
        pm.gravity.linear = np.array([0.0, 0.0, -9.81])
        pd = pm.createData()
        entries["pinocchio pin.rnea"] = lambda q, v, a: pin.rnea(pm, pd, q, v, a)
        ref = pin.rnea(pm, pd, q, v, a)
        ours = m.rnea(q, v, a)
        if not np.allclose(ours, ref, rtol=1e-12, atol=1e-12):
            print(f"results differ: flexjoint {ours} vs pinocchio {ref}", file=sys.stderr)
            return 1
    except ImportError:
        print("pinocchio not installed: timing flexjoint only", file=sys.stderr)
    for f in entries.values():  # warm-up
        per_call_ns(f, q, v, a, args.calls // 10 + 1)
    times = {name: [] for name in entries}
    for _ in range(args.rounds):
        for name, f in entries.items():
            times[name].append(per_call_ns(f, q, v, a, args.calls))
    med = {name: statistics.median(t) for name, t in times.items()}
    for name, t in med.items():
        print(f"{name:<24} {t:8.1f} ns/call (median of {args.rounds} rounds of {args.calls:,})")
    if len(med) == 2:
        ours, theirs = med.values()
        print(f"ratio flexjoint / pinocchio {ours / theirs:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
