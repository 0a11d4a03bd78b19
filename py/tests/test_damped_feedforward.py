"""DampedFeedforward and TorqueTracking (001 slides, "Presence of dissipative terms",
"Linear control"): D = 0 equals Feedforward, the dynamic calling convention, a simulated
damped plant tracked by TorqueTracking and LinearTracking, and bad inputs."""

from __future__ import annotations

import numpy as np
import pytest

import flexjoint as fj

PANDA = fj.Model.panda_arm()
HOME = np.array([0.0, -0.6, 0.0, -2.2, 0.0, 1.6, 0.8])


def damped(d_spring: float = 5.0) -> fj.ElasticDrives:
    return fj.ElasticDrives.uniform(7, 0.5, 5000.0, 0.2, 0.3, d_spring)


def test_without_spring_damping_it_equals_feedforward() -> None:
    drives = fj.ElasticDrives.uniform(7, 0.5, 5000.0, 0.2, 0.3)
    ff = fj.Feedforward(PANDA, drives)
    dff = fj.DampedFeedforward(PANDA, drives)
    assert not dff.is_dynamic and dff.nv == 7
    rng = np.random.default_rng(3)
    for t in [0.0, 0.5, -1.0]:
        r = rng.uniform(-1.0, 1.0, (5, 7))
        tau, theta, dtheta = ff.compute(r)
        out = dff.compute(t, r)
        assert len(out) == 6
        for a, b in zip((tau, theta, dtheta), out[:3]):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(out[4], 5000.0 * (out[1] - r[0]))
        # The five-array form gives the same.
        five = dff.compute(t, *r)
        np.testing.assert_array_equal(five[0], out[0])
    # Linear tracking: t is optional without spring damping.
    lt = fj.LinearTracking(PANDA, drives, 100.0, 10.0)
    s = (HOME, HOME + 0.01, np.zeros(7), np.zeros(7))
    r = rng.uniform(-1.0, 1.0, (5, 7))
    np.testing.assert_array_equal(lt.compute(*s, r), lt.compute(*s, r, t=3.0))


def test_the_damped_feedforward_is_a_dynamic_law() -> None:
    ref = fj.Reference.sines(HOME, 0.3, 0.5)
    dff = fj.DampedFeedforward(PANDA, damped())
    assert dff.is_dynamic and dff.anchor_time is None
    theta0, dtheta0 = dff.initial_motor_state(0.0, ref.sample(0.0))
    assert dff.anchor_time is None
    out0 = dff.compute(0.0, ref.sample(0.0))
    np.testing.assert_array_equal(out0[1], theta0)
    np.testing.assert_array_equal(out0[2], dtheta0)
    assert dff.anchor_time == 0.0
    # Along the reference θ̇_d is the rate of θ_d (central difference over ±1 µs).
    outs = {t: dff.compute(t, ref.sample(t)) for t in [0.1 - 1e-6, 0.1, 0.1 + 1e-6]}
    rate = (outs[0.1 + 1e-6][1] - outs[0.1 - 1e-6][1]) / 2e-6
    np.testing.assert_allclose(rate, outs[0.1][2], atol=1e-6)
    # reset forgets; a start given by the user applies at the next first call.
    dff.reset()
    assert dff.anchor_time is None
    np.testing.assert_array_equal(dff.compute(0.0, ref.sample(0.0))[0], out0[0])
    dff.set_initial_motor_position(HOME)
    dff.reset()
    np.testing.assert_array_equal(dff.compute(0.0, ref.sample(0.0))[1], HOME)
    dff.clear_initial_motor_position()
    dff.reset()
    np.testing.assert_array_equal(dff.compute(0.0, ref.sample(0.0))[1], theta0)


@pytest.mark.parametrize("law", ["torque", "linear"])
def test_the_damped_plant_tracks_the_reference(law: str) -> None:
    drives = damped()
    goal = HOME + np.array([0.4, 0.3, 0.4, 0.3, 0.5, 0.4, 0.6])
    ref = fj.Reference.rest_to_rest(HOME, goal, 1.0)
    theta0, dtheta0 = fj.DampedFeedforward(PANDA, drives).initial_motor_state(0.0, ref.sample(0.0))
    x0 = np.concatenate([HOME, theta0, np.zeros(7), dtheta0])
    controller: fj.TorqueTracking | fj.LinearTracking
    if law == "torque":
        controller = fj.TorqueTracking(PANDA, drives, 1000.0, 50.0, 2.0, 2e-3)
    else:
        controller = fj.LinearTracking(PANDA, drives, 1000.0, 50.0)
    sim = fj.Simulation(PANDA, drives, controller, reference=ref, x0=x0)
    summary = sim.run(1.5)["summary"]
    assert summary["max_tracking_error"] < 1e-6
    # A rerun after reset restarts the law's internal dynamics: the same run.
    sim.reset()
    assert sim.run(1.5)["summary"]["max_tracking_error"] == summary["max_tracking_error"]


def test_torque_tracking_on_the_nominal_state_is_the_feedforward() -> None:
    drives = damped()
    tt = fj.TorqueTracking(PANDA, drives, 1000.0, 50.0, 2.0, 2e-3)
    assert tt.joint_torque is None and tt.desired_joint_torque is None
    dff = fj.DampedFeedforward(PANDA, drives)
    r = fj.Reference.sines(HOME, 0.3, 0.5).sample(0.2)
    tau_d, theta_d, dtheta_d, _, tau_j, dtau_j = dff.compute(0.2, r)
    tau = tt.compute(0.2, r[0], theta_d, r[1], dtheta_d, r)
    np.testing.assert_allclose(tau, tau_d, rtol=0, atol=1e-9)
    assert tt.desired_joint_torque is not None and tt.joint_torque is not None
    np.testing.assert_allclose(tt.desired_joint_torque, tau_j, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tt.joint_torque, tau_j, rtol=0, atol=1e-9)
    assert tt.desired_joint_torque_rate is not None
    np.testing.assert_allclose(tt.desired_joint_torque_rate, dtau_j, rtol=0, atol=1e-12)
    tt.reset()
    assert repr(tt) == "TorqueTracking(nv=7)"


def test_bad_inputs_raise_value_error() -> None:
    drives = damped()
    dff = fj.DampedFeedforward(PANDA, drives)
    r = fj.Reference.sines(HOME, 0.3, 0.5).sample(0.0)
    with pytest.raises(ValueError, match="time t"):
        dff.compute(float("nan"), r)
    with pytest.raises(ValueError, match="q_d"):
        dff.compute(0.0, r[:, :6])
    bad = r.copy()
    bad[2, 1] = np.inf
    with pytest.raises(ValueError, match="non-finite"):
        dff.compute(0.0, bad)
    with pytest.raises(ValueError, match="theta0"):
        dff.set_initial_motor_position(np.zeros(6))
    # A jump back in time by more than 36 time constants D/K: reset first.
    dff.compute(1.0, r)
    with pytest.raises(ValueError, match="reset"):
        dff.compute(0.0, r)
    # Linear tracking with spring damping needs the time.
    lt = fj.LinearTracking(PANDA, drives, 100.0, 10.0)
    s = (HOME, HOME, np.zeros(7), np.zeros(7))
    with pytest.raises(ValueError, match="t=t"):
        lt.compute(*s, r)
    assert np.isfinite(lt.compute(*s, r, t=0.0)).all()
    tt = fj.TorqueTracking(PANDA, drives, 100.0, 10.0, 1.0, 1e-3)
    with pytest.raises(ValueError, match="q"):
        tt.compute(0.0, HOME[:6], HOME, np.zeros(7), np.zeros(7), r)
    with pytest.raises(ValueError):
        fj.TorqueTracking(PANDA, drives, 100.0, 10.0, -1.0, 1e-3)
    with pytest.raises(ValueError, match="kd_j"):
        fj.TorqueTracking(PANDA, drives, 100.0, 10.0, 1.0, np.ones(3))
    with pytest.raises(ValueError, match="drives"):
        fj.DampedFeedforward(PANDA, fj.ElasticDrives.uniform(3, 0.5, 5000.0))
