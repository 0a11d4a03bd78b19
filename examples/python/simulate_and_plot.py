"""Run the papers' experiments with the Rust simulator and plot them.

Run:  python examples/python/simulate_and_plot.py [OUTPUT_DIR]

Writes elastic-cancel.mcap (open it in Foxglove), elastic-cancel-link-gravity.png (Fig. 1/2
of the paper: link and motor positions, torques) and elastic-pd.png (Fig. 3) into OUTPUT_DIR
(default: a new temporary directory). Needs matplotlib for the PNGs.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

import flexjoint as fj


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else Path(tempfile.mkdtemp(prefix="flexjoint-"))
    out.mkdir(parents=True, exist_ok=True)

    for name, description in fj.scenarios():
        print(f"{name:28s} {description}")

    # q == q0: the gravity-loaded link follows its gravity-free twin exactly
    mcap = out / "elastic-cancel.mcap"
    r = fj.simulate("elastic-cancel", mcap=mcap)
    print(r["summary"]["text"])
    print(f"max |q - q0| = {np.max(np.abs(r['q'] - r['twin_q'])):.2e} rad, file {mcap}")
    back = fj.read_mcap(mcap)
    assert np.array_equal(back["q"], r["q"])

    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("matplotlib is not installed (pip install 'flexjoint[plot]'): no plots")
        return 0
    from flexjoint.plot import plot_run

    link_gravity = fj.simulate("elastic-cancel-link-gravity")
    plot_run(link_gravity, out / "elastic-cancel-link-gravity.png")
    plot_run(fj.simulate("elastic-pd"), out / "elastic-pd.png")
    plot_run(mcap, out / "elastic-cancel.png")  # from the MCAP file
    for png in sorted(out.glob("*.png")):
        print("wrote", png)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
