"""The plants of flex-sim (ElasticPlant, NonlinearPlant, AntagonisticPlant,
VariableStiffnessPlant): state derivatives against hand computations on the single link of
Sect. 2.1 of 000_daacad520e10b47d.txt, argument checks."""

from __future__ import annotations

import numpy as np
import pytest

import flexjoint as fj

# The single link (N·mm units): M = 8.333, B = 50, m d g0 = 245.25, K = 100, D_q = 0.1,
# D_theta = 1.
M, B, K, DQ, DTH, MDG0 = 8.333, 50.0, 100.0, 0.1, 1.0, 245.25
LINK = fj.Model.single_link()
X = [0.4, 0.1, -0.3, 0.7]  # (q, theta, dq, dtheta)


def elastic_rhs(x: list[float], tau: float) -> list[float]:
    q, th, v, w = x
    ddq = (K * (th - q) - MDG0 * np.sin(q) - DQ * v) / M
    ddth = (tau - DTH * w - K * (th - q)) / B
    return [v, w, ddq, ddth]


def test_elastic_plant_single_link() -> None:
    plant = fj.ElasticPlant(LINK, fj.ElasticDrives(B, K, DQ, DTH))
    assert plant.nv == 1 and plant.state_dim == 4 and plant.input_dim == 1
    assert repr(plant) == "ElasticPlant(nv=1, motors=1)"
    for tau in (0.0, 2.5, -10.0):
        dx = plant.derivative(0.0, X, [tau])
        assert dx.shape == (4,) and dx.dtype == np.float64
        np.testing.assert_allclose(dx, elastic_rhs(X, tau), rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match=r"^x: expected shape \(4,\), got \(3,\)$"):
        plant.derivative(0.0, X[:3], [0.0])
    with pytest.raises(ValueError, match=r"^u: expected shape \(1,\), got \(2,\)$"):
        plant.derivative(0.0, X, [0.0, 1.0])
    with pytest.raises(ValueError, match="drives"):
        fj.ElasticPlant(fj.Model.two_link(), fj.ElasticDrives(B, K, DQ, DTH))


def test_nonlinear_plant_linear_and_cubic() -> None:
    lin = fj.NonlinearPlant(LINK, fj.Linear(K), B, DQ, DTH)
    assert lin.state_dim == 4 and lin.input_dim == 1
    np.testing.assert_allclose(lin.derivative(0.0, X, [1.5]), elastic_rhs(X, 1.5), rtol=1e-12)
    cubic = fj.Cubic(100.0, 500.0)
    plant = fj.NonlinearPlant(LINK, cubic, B, DQ, DTH)
    q, th, v, w = X
    tau_e = cubic.torque(q - th)
    expected = [v, w, (-MDG0 * np.sin(q) - DQ * v - tau_e) / M, (1.5 - DTH * w + tau_e) / B]
    np.testing.assert_allclose(plant.derivative(0.0, X, [1.5]), expected, rtol=1e-12)


def test_antagonistic_plant() -> None:
    t = fj.Cubic(100.0, 500.0)
    plant = fj.AntagonisticPlant(LINK, t, B, DQ, DTH)
    assert plant.state_dim == 6 and plant.input_dim == 2
    q, th1, th2, v, w1, w2 = 0.2, 0.3, 0.0, 0.1, -0.2, 0.4
    u = [1.0, -2.0]
    e1, e2 = t.torque(q - th1), t.torque(q - th2)
    expected = [
        v,
        w1,
        w2,
        (-MDG0 * np.sin(q) - DQ * v - e1 - e2) / M,
        (u[0] - DTH * w1 + e1) / B,
        (u[1] - DTH * w2 + e2) / B,
    ]
    dx = plant.derivative(0.0, [q, th1, th2, v, w1, w2], u)
    np.testing.assert_allclose(dx, expected, rtol=1e-12)
    with pytest.raises(ValueError, match=r"^b: expected shape \(2,\), got \(3,\)$"):
        fj.AntagonisticPlant(LINK, t, [1.0, 2.0, 3.0])


def test_variable_stiffness_plant() -> None:
    q, th, v, w, k, dk = 0.2, 0.1, 0.3, -0.1, 120.0, 2.0
    x = [q, th, v, w, k, dk]
    tau, u_k = 3.0, -5.0
    base = [v, w, (k * (th - q) - MDG0 * np.sin(q)) / M, (tau - k * (th - q)) / B, dk]
    for stiffness, gamma in (("direct", 1.0), (2.0, 2.0)):
        plant = fj.VariableStiffnessPlant(LINK, B, stiffness=stiffness)
        assert plant.state_dim == 6 and plant.input_dim == 2
        dx = plant.derivative(0.0, x, [tau, u_k])
        np.testing.assert_allclose(dx, base + [gamma * u_k], rtol=1e-12)
    np.testing.assert_allclose(
        fj.VariableStiffnessPlant(LINK, B).derivative(0.0, x, [tau, u_k]), base + [u_k]
    )
    with pytest.raises(ValueError, match="stiffness"):
        fj.VariableStiffnessPlant(LINK, B, stiffness="linear")
    with pytest.raises(ValueError, match="^b"):
        fj.VariableStiffnessPlant(LINK, [1.0, 2.0])
