"""The laws for drives with spring damping (001 slides): composite control and FL of relative degree 3."""

from __future__ import annotations

import numpy as np
import pytest

import flexjoint as fj


def test_torque_is_rigid_computed_torque_plus_fast_damping() -> None:
    model = fj.Model.two_link()
    b, k = np.array([0.05, 0.04]), np.array([2000.0, 1500.0])
    drives = fj.ElasticDrives(b=b, k=k, d_q=0.1, d_theta=0.2, d_spring=1.0)
    law = fj.CompositeControl(model, drives, kp=100.0, kd=20.0, zeta=0.6)
    q, th, dq, dth = np.array([0.3, -0.5]), np.array([0.32, -0.49]), np.array([0.4, -0.1]), np.array([0.2, 0.3])
    qd, dqd, ddqd = np.array([0.1, -0.4]), np.array([0.5, 0.2]), np.array([-1.0, 2.0])
    tau = law.compute(q, th, dq, dth, qd, dqd, ddqd, np.zeros(2), np.zeros(2))
    a = ddqd + 20.0 * (dqd - dq) + 100.0 * (qd - q)
    slow = model.rnea(q, dq, a) + b * a + 0.3 * dq
    m_ii = np.diag(model.mass_matrix(q))
    k_v = 2 * 0.6 * b * np.sqrt((1 / b + 1 / m_ii) / k)
    fast = -k_v * k * (dth - dq)
    assert law.slow_torque is not None and law.fast_gain is not None
    np.testing.assert_allclose(law.slow_torque, slow, rtol=0, atol=1e-12)
    np.testing.assert_allclose(law.fast_gain, k_v, rtol=1e-14)
    np.testing.assert_allclose(tau, slow + fast, rtol=0, atol=1e-12)


def test_tracking_error_shrinks_with_stiffness_in_a_simulation() -> None:
    model = fj.Model.two_link()
    ref = fj.Reference.sines([-0.5, 0.8], [0.5, 0.4], [1.0 / (2 * np.pi), 1.5 / (2 * np.pi)], [0.0, 1.0])
    errors = []
    for k in (1e3, 1e4):
        drives = fj.ElasticDrives.uniform(2, 0.05, k)
        sim = fj.Simulation(model, drives, fj.CompositeControl(model, drives, 100.0, 20.0), reference=ref)
        run = sim.run(2.0)
        late = run["t"] >= 1.0
        errors.append(np.abs(run["q"][late] - run["ref_q"][late]).max())
    # O(K^-1/2): ten times the stiffness, about a third of the error.
    assert errors[1] < 0.45 * errors[0], errors


def test_bad_arguments_raise() -> None:
    model = fj.Model.two_link()
    drives = fj.ElasticDrives.uniform(2, 0.05, 1000.0)
    with pytest.raises(ValueError):
        fj.CompositeControl(model, drives, 100.0, 20.0, zeta=0.0)
    law = fj.CompositeControl(model, drives, 100.0, 20.0)
    with pytest.raises(ValueError):
        law.compute([np.nan, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], np.zeros((5, 2)))


def test_feedback_linearization_with_spring_damping_is_third_order() -> None:
    model = fj.Model.two_link()
    damped = fj.ElasticDrives.uniform(2, 0.05, 200.0, d_spring=0.5)
    ref = fj.Reference.sines([-0.5, 0.8], [0.5, 0.4], [1.0 / (2 * np.pi), 1.5 / (2 * np.pi)], [0.0, 1.0])
    law = fj.FeedbackLinearization(model, damped, lam=10.0)
    run = fj.Simulation(model, damped, law, reference=ref).run(4.0)
    late = run["t"] >= 3.0
    assert np.abs(run["q"][late] - run["ref_q"][late]).max() < 1e-8
    fj.FeedbackLinearization(model, damped, gains=(1000.0, 300.0, 30.0))
    with pytest.raises(ValueError, match="relative degree is 3"):
        fj.FeedbackLinearization(model, damped, gains=(1e4, 4e3, 600.0, 40.0))
    with pytest.raises(ValueError, match="some joints only"):
        fj.FeedbackLinearization(model, fj.ElasticDrives([0.05, 0.05], [200.0, 200.0], d_spring=[0.5, 0.0]), lam=10.0)


def test_torque_tracking_from_a_torque_sensor_equals_the_state_path() -> None:
    model = fj.Model.panda_arm()
    drives = fj.ElasticDrives.uniform(7, 0.5, 5000.0, d_spring=5.0)
    ref = fj.Reference.rest_to_rest([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8], [0.3, -0.1, 0.2, -1.8, 0.3, 2.0, 1.0], 2.0)
    a = fj.TorqueTracking(model, drives, 200.0, 20.0, 2.0, 0.01)
    b = fj.TorqueTracking(model, drives, 200.0, 20.0, 2.0, 0.01)
    r = ref.sample(0.5)
    q = r[0] + 0.01
    th, dq, dth = r[0] + 0.02, np.full(7, 0.1), np.full(7, -0.2)
    tau = a.compute(0.5, q, th, dq, dth, r)
    sensor = b.compute_with_torque(0.5, th, dth, 5000.0 * (th - q), 5000.0 * (dth - dq), r)
    np.testing.assert_allclose(sensor, tau, rtol=0, atol=1e-9)
    with pytest.raises(ValueError):
        b.compute_with_torque(0.6, th, dth, np.full(7, np.nan), dth, ref.sample(0.6))
