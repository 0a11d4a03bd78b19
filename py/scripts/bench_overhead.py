#!/usr/bin/env python3
"""Per-call cost of ``flexjoint.Model.rnea`` from Python, and of ``pinocchio.rnea`` if installed.

Usage::

    python py/scripts/bench_overhead.py [--number N] [--repeat R]

Both libraries run on the same URDF (``assets/urdf/ur5.urdf``, located from this file's
path) with the same float64 inputs. Each figure is the median over ``--repeat`` timeit runs
of ``--number`` calls, in nanoseconds per call. The "1-DoF" rows use a model with a single
revolute joint, whose computation is negligible: they measure the binding overhead itself
(argument conversion, result allocation, call dispatch). Either package may be missing; its
rows are then skipped. On a busy machine (parallel builds) the numbers are noisy: compare
figures from one run only.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import timeit
from pathlib import Path
from typing import Any, Callable

import numpy as np

REPO = Path(__file__).resolve().parents[2]
UR5 = REPO / "assets" / "urdf" / "ur5.urdf"


def per_call_ns(fn: Callable[[], Any], number: int, repeat: int) -> float:
    fn()  # warm up
    runs = timeit.repeat(fn, number=number, repeat=repeat)
    return statistics.median(runs) / number * 1e9


def states(nv: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    return rng.uniform(-1, 1, nv), rng.standard_normal(nv), rng.standard_normal(nv)


def bench_flexjoint(number: int, repeat: int) -> list[tuple[str, float]]:
    try:
        import flexjoint as fj
    except ImportError as e:
        print(f"flexjoint not importable ({e}); skipping its rows")
        return []
    m = fj.Model.from_urdf(UR5)
    q, v, a = states(m.nv)
    ql, vl, al = q.tolist(), v.tolist(), a.tolist()
    one = fj.Model.single_link()
    q1, v1, a1 = states(1)
    return [
        ("flexjoint Model.rnea, UR5, ndarray args",
         per_call_ns(lambda: m.rnea(q, v, a), number, repeat)),
        ("flexjoint Model.rnea, UR5, list args",
         per_call_ns(lambda: m.rnea(ql, vl, al), number, repeat)),
        ("flexjoint Model.rnea, 1-DoF (binding overhead)",
         per_call_ns(lambda: one.rnea(q1, v1, a1), number, repeat)),
    ]


def bench_pinocchio(number: int, repeat: int) -> list[tuple[str, float]]:
    try:
        import pinocchio as pin  # type: ignore[import-not-found, unused-ignore]
    except ImportError as e:
        print(f"pinocchio not importable ({e}); skipping its rows")
        return []
    pm = pin.buildModelFromUrdf(str(UR5))
    pd = pm.createData()
    q, v, a = states(pm.nv)
    one = pin.Model()
    j = one.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint")
    one.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    od = one.createData()
    q1, v1, a1 = states(1)
    return [
        (f"pinocchio {pin.__version__} pin.rnea, UR5, ndarray args",
         per_call_ns(lambda: pin.rnea(pm, pd, q, v, a), number, repeat)),
        ("pinocchio pin.rnea, 1-DoF (binding overhead)",
         per_call_ns(lambda: pin.rnea(one, od, q1, v1, a1), number, repeat)),
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--number", type=int, default=20000, help="calls per timeit run")
    parser.add_argument("--repeat", type=int, default=15, help="timeit runs (median taken)")
    args = parser.parse_args()
    print(f"Python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}; "
          f"median of {args.repeat} x {args.number} calls")
    rows = bench_flexjoint(args.number, args.repeat) + bench_pinocchio(args.number, args.repeat)
    if not rows:
        print("nothing to measure")
        return 1
    width = max(len(name) for name, _ in rows)
    for name, ns in rows:
        print(f"{name:<{width}}  {ns:8.0f} ns/call")
    return 0


if __name__ == "__main__":
    sys.exit(main())
