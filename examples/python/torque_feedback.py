"""Laws for arms with joint-torque sensors and spring damping (001 slides).

Run:  python examples/python/torque_feedback.py

The Panda arm with elastic joints (B = 0.5, K = 5000) and spring damping D = 5:
1. motor-inertia shaping: the motor PD + g(q_d) alone, and inside fj.InertiaShaping
   (joint-torque feedback that makes the motors look ten times lighter);
2. the same law fed by a torque sensor (theta, dtheta, tau_j, dtau_j) instead of link encoders;
3. tracking with the damped feedforward (fj.TorqueTracking) and feedback linearization of
   relative degree 3, exact on the damped robot.
"""

from __future__ import annotations

import numpy as np

import flexjoint as fj

Q0 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])


def settling_time(run: dict, q_d: np.ndarray, band: float = 0.02) -> float:
    """Last time any joint is outside +-2 % of its step around q_d."""
    step = np.abs(q_d - Q0)
    outside = (np.abs(run["q"] - q_d) > band * step).any(axis=1)
    return float(run["t"][outside][-1]) if outside.any() else 0.0


def main() -> None:
    model = fj.Model.panda_arm()
    drives = fj.ElasticDrives.uniform(7, 0.5, 5000.0, d_spring=5.0)
    q_d = Q0 + 0.3 * np.array([1, -1, 1, -1, 1, -1, 1])

    # 1. Joint-torque feedback around the motor PD with constant gravity compensation.
    b_theta = np.full(7, 0.05)
    seen = fj.ElasticDrives.uniform(7, 0.05, 5000.0, d_spring=5.0)  # the robot the PD sees
    plain = fj.PdConstantGravity(model, drives, kp=200.0, kd=20.0, q_d=q_d)
    shaped = fj.InertiaShaping(drives, b_theta, fj.PdConstantGravity(model, seen, kp=200.0, kd=20.0, q_d=q_d))
    theta0 = Q0 + np.linalg.solve(np.diag(drives.stiffness), model.gravity(Q0))
    x0 = np.concatenate([Q0, theta0, np.zeros(7), np.zeros(7)])
    for name, law in [("motor PD + g(q_d)", plain), ("inside InertiaShaping", shaped)]:
        run = fj.Simulation(model, drives, law, x0=x0).run(3.0)
        print(f"{name:>22}: settles in {settling_time(run, q_d):.2f} s, "
              f"final error {np.abs(run['q'][-1] - q_d).max():.1e} rad, "
              f"max joint torque {np.abs(run['tau_j']).max():.1f} N m")

    # 2. A torque sensor instead of link encoders gives the same torque.
    q, th = Q0 + 0.01, theta0 + 0.02
    dq, dth = np.full(7, 0.1), np.full(7, -0.1)
    k = drives.stiffness
    a = shaped.compute(q, th, dq, dth)
    b = shaped.compute_with_torque(th, dth, k * (th - q), k * (dth - dq))
    print(f"encoders vs torque sensor: max |delta tau| = {np.abs(a - b).max():.1e} N m")

    # 3. Tracking on the damped robot: torque tracking on the damped feedforward, and
    #    feedback linearization of relative degree 3 (q''' = v).
    ref = fj.Reference.rest_to_rest(Q0, q_d, 2.0)
    laws = {
        "TorqueTracking": fj.TorqueTracking(model, drives, 1000.0, 50.0, 2.0, 2e-3),
        "FeedbackLinearization (3rd order)": fj.FeedbackLinearization(model, drives, lam=20.0),
    }
    for name, law in laws.items():
        run = fj.Simulation(model, drives, law, reference=ref).run(3.0)
        print(f"{name:>34}: max |q - q_d| = {run['summary']['max_tracking_error']:.1e} rad")


if __name__ == "__main__":
    main()
