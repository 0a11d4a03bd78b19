"""The antagonistic VSA deformation problem, system (40) of the paper (Fig. 6).

Run:  python examples/python/antagonistic_solver.py

tau_e(phi10) + tau_e(phi20) = a1,  sigma(phi10) + sigma(phi20) = sigma_t
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

import flexjoint as fj


def main() -> None:
    cubic = fj.Cubic(100.0, 500.0)  # K = 100, Kc = 500 [N·mm/rad] (Sect. 4.1)
    phi10, phi20 = fj.solve_antagonistic(cubic, a1=10.0, sigma_t=220.0, guess=(0.1, -0.02))
    print(f"Fig. 6: (phi10, phi20) = ({phi10:.4f}, {phi20:.4f}) rad  (paper: 0.1136, -0.0209)")
    _, _, iterations, residual = fj.solve_antagonistic_full(cubic, 10.0, 220.0, (0.1, -0.02))
    print(f"  Newton iterations = {iterations}, residual = {residual:.1e}")

    # Tracking a slowly varying right-hand side, warm-started from the previous solution.
    solver = fj.AntagonisticNewton()
    worst = 0
    for a1 in np.linspace(10.0, -10.0, 201):
        solver.solve(cubic, float(a1), 220.0, measured=(phi10, phi20))
        worst = max(worst, solver.last_iterations)
    print(
        f"  a1 from 10 to -10 with warm start: at most {worst} iterations per solve, "
        f"{solver.mean_iterations:.2f} on average"
    )

    # The characteristics, vectorised over arrays.
    phi = np.linspace(-0.2, 0.2, 5)
    print("cubic sigma(phi) =", cubic.stiffness(phi))
    vsa = fj.VsaII(800.0, 1.5)  # the VSA-II of Sect. 5.2
    print(f"VSA-II domain |phi| < {vsa.phi_max:.4f} rad, sigma(0) = {vsa.stiffness(0.0):.1f}")
    print("VSA-II tau_e(phi) =", np.round(vsa.torque(phi), 3))

    # Errors are exceptions, never NaN.
    cases: list[tuple[Callable[[], object], str]] = [
        (lambda: fj.solve_antagonistic(cubic, 10.0, 220.0, (0.05, 0.05)), "theta1 = theta2"),
        (lambda: fj.solve_antagonistic(cubic, 10.0, 150.0, (0.1, -0.02)), "sigma_t < 2K"),
        (lambda: vsa.torque(2.0), "VSA-II outside its domain"),
    ]
    for call, what in cases:
        try:
            call()
        except fj.FlexError as e:
            print(f"{what:26s} -> {type(e).__name__}: {e}")


if __name__ == "__main__":
    main()
