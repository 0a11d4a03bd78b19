"""fj.InertiaShaping: motor-inertia shaping with a joint-torque sensor (001 slides,
"Full-state feedback", generalized to D_theta != 0)."""

from __future__ import annotations

import numpy as np
import pytest

import flexjoint as fj

N = 7
B, K, B_THETA = 0.5, 5000.0, 0.05
Q0 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
Q_D = Q0 + 0.3 * np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0])


def drives(b: float = B, d_spring: float = 5.0) -> fj.ElasticDrives:
    return fj.ElasticDrives.uniform(N, b, K, d_q=0.1, d_theta=0.3, d_spring=d_spring)


def state() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    i = np.arange(N, dtype=float)
    q = 0.3 * np.sin(i + 1.0)
    return q, q + 0.002 * (i - 3.0), 0.4 - 0.1 * i, -0.2 + 0.07 * i


def test_the_torque_is_the_shaping_formula() -> None:
    model = fj.Model.panda_arm()
    d = drives()
    outer = fj.PdConstantGravity(model, drives(B_THETA), 200.0, 10.0, Q_D)
    law = fj.InertiaShaping(d, B_THETA, outer)
    assert law.nv == N
    assert law.auxiliary_input is None
    q, th, dq, dth = state()
    tau = law.compute(q, th, dq, dth)
    u = outer.compute(q, th, dq, dth)
    tau_j, dtau_j = K * (th - q), K * (dth - dq)
    r = B / B_THETA
    want = r * u + (1.0 - r) * (tau_j + 5.0 / K * dtau_j + 0.3 * dth)
    np.testing.assert_allclose(tau, want, rtol=1e-12, atol=1e-9)
    assert law.auxiliary_input is not None
    np.testing.assert_array_equal(law.auxiliary_input, u)
    assert law.joint_torque is not None and law.joint_torque_rate is not None
    np.testing.assert_allclose(law.joint_torque, tau_j, rtol=1e-12)
    np.testing.assert_allclose(law.joint_torque_rate, dtau_j, rtol=1e-12)
    np.testing.assert_array_equal(law.b_theta, np.full(N, B_THETA))
    shaped = law.shaped_drives
    np.testing.assert_array_equal(shaped.motor_inertia, np.full(N, B_THETA))
    np.testing.assert_array_equal(shaped.stiffness, d.stiffness)
    np.testing.assert_array_equal(shaped.spring_damping, d.spring_damping)
    np.testing.assert_array_equal(shaped.motor_damping, d.motor_damping)
    np.testing.assert_array_equal(law.drives.motor_inertia, d.motor_inertia)
    assert law.outer is outer
    assert "InertiaShaping(nv=7" in repr(law)
    # B_theta = B: the outer torque itself.
    same = fj.InertiaShaping(d, B, outer)
    np.testing.assert_array_equal(same.compute(q, th, dq, dth), u)


def test_compute_with_torque_equals_compute() -> None:
    model = fj.Model.panda_arm()
    d = drives()
    q, th, dq, dth = state()
    tau_j, dtau_j = K * (th - q), K * (dth - dq)
    tau0 = np.linspace(-0.5, 0.5, N)
    outers: list[fj.MotorPd | fj.GravityCancellation] = [
        fj.MotorPd(model, drives(B_THETA), 200.0, 10.0, Q_D),
        fj.GravityCancellation(model, drives(B_THETA)),  # uses q, dq: reconstructed
    ]
    for outer in outers:
        law = fj.InertiaShaping(d, B_THETA, outer)
        a = law.compute(q, th, dq, dth, tau0)
        b = law.compute_with_torque(th, dth, tau_j, dtau_j, tau0)
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-9)
        assert law.joint_torque is not None
        np.testing.assert_array_equal(law.joint_torque, tau_j)


def test_bad_inputs_raise_value_error() -> None:
    model = fj.Model.panda_arm()
    d = drives()
    outer = fj.MotorPd(model, drives(B_THETA), 200.0, 10.0, Q_D)
    with pytest.raises(ValueError, match="B_theta"):
        fj.InertiaShaping(d, 0.0, outer)
    with pytest.raises(ValueError, match="B_theta"):
        fj.InertiaShaping(d, -1.0, outer)
    with pytest.raises(ValueError, match="b_theta"):
        fj.InertiaShaping(d, np.ones(6), outer)
    with pytest.raises(ValueError, match="b_theta"):
        fj.InertiaShaping(d, np.nan, outer)
    with pytest.raises(ValueError, match="outer law"):
        fj.InertiaShaping(fj.ElasticDrives.uniform(6, B, K), B_THETA, outer)
    with pytest.raises(TypeError, match="outer"):
        fj.InertiaShaping(d, B_THETA, lambda *args: np.zeros(N))  # type: ignore[arg-type]
    law = fj.InertiaShaping(d, B_THETA, outer)
    q, th, dq, dth = state()
    with pytest.raises(ValueError, match="q: expected shape"):
        law.compute(q[:6], th, dq, dth)
    bad = dq.copy()
    bad[2] = np.inf
    with pytest.raises(ValueError, match="dq contains a non-finite value"):
        law.compute(q, th, bad, dth)
    with pytest.raises(ValueError, match="tau_j: expected shape"):
        law.compute_with_torque(th, dth, np.ones(6), dth)
    with pytest.raises(ValueError, match="dtau_j contains a non-finite value"):
        law.compute_with_torque(th, dth, dth, bad)
    with pytest.raises(ValueError, match="tau0"):
        law.compute(q, th, dq, dth, np.ones(3))
    assert law.auxiliary_input is None  # no call succeeded yet
    law.compute(q, th, dq, dth)


@pytest.mark.parametrize("kind", ["pd_constant_gravity", "motor_pd"])
def test_the_shaped_robot_moves_like_the_robot_with_b_theta(kind: str) -> None:
    model = fj.Model.panda_arm()
    heavy = drives()
    th0 = Q0 + 0.0  # at rest; the same start for both robots
    x0 = np.concatenate([Q0, th0, np.zeros(2 * N)])

    def outer(d: fj.ElasticDrives) -> fj.MotorPd | fj.PdConstantGravity:
        if kind == "motor_pd":
            return fj.MotorPd(model, d, 200.0, 10.0, Q_D)
        return fj.PdConstantGravity(model, d, 200.0, 10.0, Q_D)

    shaping = fj.InertiaShaping(heavy, B_THETA, outer(drives(B_THETA)))
    light = shaping.shaped_drives
    shaped = fj.Simulation(model, heavy, shaping, x0=x0)
    reference = fj.Simulation(model, light, outer(light), x0=x0)
    assert "controller=rust" in repr(shaped)
    a, b = shaped.run(0.5), reference.run(0.5)
    assert np.abs(a["q"] - Q0).max() > 0.05  # the arm moves
    assert np.abs(a["q"] - b["q"]).max() < 1e-9
    # Without shaping the heavy robot moves differently.
    plain = fj.Simulation(model, heavy, outer(heavy), x0=x0).run(0.5)
    assert np.abs(plain["q"] - b["q"]).max() > 1e-3
