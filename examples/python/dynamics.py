"""Rigid-body dynamics with flexjoint: RNEA, its time derivatives, gravity, mass matrix.

Run:  python examples/python/dynamics.py
"""

from __future__ import annotations

import numpy as np

import flexjoint as fj


def main() -> None:
    m = fj.Model.ur5()  # or fj.Model.from_urdf("assets/urdf/ur5.urdf")
    print(m, m.joint_names)

    rng = np.random.default_rng(0)
    q, v, a, jerk, snap = rng.standard_normal((5, m.nv))

    tau = m.rnea(q, v, a)  # M(q) a + c(q, v) + g(q)
    M = m.mass_matrix(q)  # CRBA, (nv, nv)
    h = m.nonlinear_effects(q, v)  # c(q, v) + g(q)
    assert np.allclose(tau, M @ a + h)

    # forward dynamics inverts the RNEA
    assert np.allclose(m.forward_dynamics(q, v, tau), a)

    # tau, its first and second time derivatives along the motion, in one O(n) pass
    tau, dtau, ddtau = m.rnea_derivatives(q, v, a, jerk, snap)
    # check dtau against a finite difference along q(t) = q + v t + a t²/2 + ...
    h_t = 1e-6

    def tau_at(t: float) -> np.ndarray:
        qt = q + v * t + a * t**2 / 2 + jerk * t**3 / 6 + snap * t**4 / 24
        vt = v + a * t + jerk * t**2 / 2 + snap * t**3 / 6
        at = a + jerk * t + snap * t**2 / 2
        return m.rnea(qt, vt, at)

    fd = (tau_at(h_t) - tau_at(-h_t)) / (2 * h_t)
    print(f"max |dtau - finite difference| = {np.max(np.abs(dtau - fd)):.2e}")

    g, dg, ddg = m.gravity_derivatives(q, v, a)
    print("g(q)      =", np.round(g, 3))
    print("dg/dt     =", np.round(dg, 3))
    print("tool0 at  =", np.round(m.forward_kinematics(q)["tool0"][:3, 3], 3))

    link = fj.Model.single_link()  # the paper's link (N·mm)
    print("single link g(pi/2) =", link.gravity([np.pi / 2]))  # m d g0 = 245.25


if __name__ == "__main__":
    main()
