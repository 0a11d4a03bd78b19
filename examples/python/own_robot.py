"""Your robot in the loop from Python: a URDF flexjoint does not bundle (the UR10 of
assets/urdf/ur10.urdf, from the example-robot-data package) -> elastic drives -> feedback
linearization tracking a rest-to-rest motion -> plot + MCAP.

    python examples/python/own_robot.py [OUT_DIR] [--no-plot]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import flexjoint as fj

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", type=Path, default=Path("."))
    ap.add_argument("--no-plot", action="store_true")
    a = ap.parse_args()

    model = fj.Model.from_urdf(str(ROOT / "assets" / "urdf" / "ur10.urdf"))
    drives = fj.ElasticDrives(0.5, [12000.0, 12000.0, 10000.0, 6000.0, 6000.0, 6000.0])
    start = np.array([0.0, -1.2, 1.0, -0.5, 0.3, 0.0])
    goal = np.array([0.5, -0.8, 1.4, -1.0, 0.6, 0.4])
    ref = fj.Reference.rest_to_rest(start, goal, 2.0)  # degree 9: at rest at both ends
    law = fj.FeedbackLinearization(model, drives, lam=20.0)

    sim = fj.Simulation(model, drives, law, reference=ref)  # runs in Rust, GIL released
    res = sim.run(3.0, mcap=str(a.out / "ur10.mcap"))
    s = res["summary"]
    print(f"max |q - q_d| = {s['max_tracking_error']:.2e} rad, final {s['final_tracking_error']:.2e} rad")
    assert s["max_tracking_error"] < 1e-6

    # The controller believes K 0.01 % too high: see what it costs.
    wrong = fj.FeedbackLinearization(model, fj.ElasticDrives(0.5, drives.stiffness * 1.0001), lam=20.0)
    try:
        r = fj.Simulation(model, drives, wrong, reference=ref).run(3.0)
        print(f"with K 0.01 % high: max |q - q_d| = {r['summary']['max_tracking_error']:.2e} rad")
    except fj.FlexError as e:
        print(f"with K 0.01 % high the run fails: {e}")

    if not a.no_plot:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            print("matplotlib is not installed: no plot (pip install 'flexjoint[plot]')")
            return
        fj.plot.plot_run(res, out=str(a.out / "ur10.png"))
        print(f"plot: {a.out / 'ur10.png'}")


if __name__ == "__main__":
    main()
