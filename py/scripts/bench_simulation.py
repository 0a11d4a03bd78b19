"""Time a closed-loop run from Python against the same run from Rust (the flex-sim binary).

Panda arm of `panda-elastic-fl` (feedback linearization, 1 kHz sampled, predictive hold, 5 s = 50,000 RK4
steps): `fj.run_setup` of the scenario's setup file, `fj.Simulation` with the Rust FL object,
and `fj.Simulation` with a Python callable that calls the same FL object (the per-period
overhead of a Python controller). The Rust figure is the wall time of
`flex-sim run --setup` (process start-up included, a few ms). Median of 5 runs each.

    python py/scripts/bench_simulation.py [path/to/flex-sim]
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import flexjoint as fj

ROOT = Path(__file__).resolve().parents[2]
SETUP = ROOT / "crates" / "flex-sim" / "setups" / "panda-elastic-fl.toml"


def median_time(f: object, n: int = 5) -> float:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()  # type: ignore[operator]
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def main() -> None:
    binary = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "target" / "release" / "flex-sim"
    rust = median_time(lambda: subprocess.run([str(binary), "run", "--setup", str(SETUP)], check=True, capture_output=True))
    setup = median_time(lambda: fj.run_setup(str(SETUP)))

    model = fj.Model.panda_arm()
    drives = fj.ElasticDrives.uniform(7, 0.5, 5000.0)
    home = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8]
    ref = fj.Reference.sines(home, 0.3, 0.25, list(np.arange(7.0)))
    r0 = ref.sample(0.0)
    _, th0, dth0 = fj.Feedforward(model, drives).compute(r0)
    x0 = np.concatenate([r0[0], th0, r0[1], dth0])

    def rust_object() -> None:
        law = fj.FeedbackLinearization(model, drives, lam=20.0)
        fj.Simulation(model, drives, law, reference=ref, x0=x0, mode="sampled", control_period=1e-3, hold="predictive").run(5.0)

    def python_callable() -> None:
        law = fj.FeedbackLinearization(model, drives, lam=20.0)

        def f(t: float, q: np.ndarray, th: np.ndarray, dq: np.ndarray, dth: np.ndarray) -> np.ndarray:
            return law.compute(q, th, dq, dth, ref.sample(t))

        fj.Simulation(model, drives, f, reference=ref, x0=x0, mode="sampled", control_period=1e-3, hold="predictive").run(5.0)

    obj = median_time(rust_object)
    call = median_time(python_callable)
    periods = 5000
    print(f"flex-sim run --setup (Rust):            {rust * 1e3:7.1f} ms")
    print(f"fj.run_setup (same setup):              {setup * 1e3:7.1f} ms  ({setup / rust:.2f}x Rust)")
    print(f"fj.Simulation, Rust FL object:          {obj * 1e3:7.1f} ms  ({obj / rust:.2f}x Rust)")
    print(f"fj.Simulation, Python callable:         {call * 1e3:7.1f} ms  "
          f"(+{(call - obj) / periods * 1e6:.1f} us per control period)")


if __name__ == "__main__":
    main()
