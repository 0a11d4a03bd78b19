"""Controllers of flexjoint on the paper's single elastic link and on a 7-DoF arm.

Run:  python examples/python/controllers.py

A tiny closed loop in Python (explicit Euler, for illustration only; the Rust simulator of
``fj.simulate`` uses RK4): the PD regulator with dynamic gravity cancellation (19-21) brings
the link to q_d = pi/2 although K = 100 < m d g0 = 245.25 (Sect. 3.1 of the paper).
"""

from __future__ import annotations

import numpy as np

import flexjoint as fj

M, B, K, DQ, DTH, MDG0 = 8.333, 50.0, 100.0, 0.1, 1.0, 245.25


def single_link_regulation() -> None:
    link = fj.Model.single_link()
    drives = fj.ElasticDrives(B, K, DQ, DTH)
    pd = fj.CancellingPd(link, drives, kp=100.0, kd=80.0, q_d=[np.pi / 2])
    q = th = dq = dth = 0.0
    dt = 1e-4
    for _ in range(int(40.0 / dt)):
        tau = pd.compute([q], [th], [dq], [dth])[0]
        ddq = (K * (th - q) - MDG0 * np.sin(q) - DQ * dq) / M  # link (1)
        ddth = (tau - K * (th - q) - DTH * dth) / B  # motor (2)
        q, dq = q + dt * dq, dq + dt * ddq
        th, dth = th + dt * dth, dth + dt * ddth
    print(f"CancellingPd: q(40 s) = {q:.5f} rad (q_d = {np.pi / 2:.5f})")
    print(f"  motor equilibrium theta_d = {pd.motor_equilibrium()[0]:.5f} rad, theta = {th:.5f}")


def baselines() -> None:
    link = fj.Model.single_link()
    drives = fj.ElasticDrives(B, 500.0, DQ, DTH)
    state = ([0.3], [0.4], [0.0], [0.0])
    for cls in (fj.MotorPd, fj.PdConstantGravity, fj.PdOnlineGravity, fj.PdQuasiStatic):
        law = cls(link, drives, 100.0, 80.0, [np.pi / 2])
        print(f"{cls.__name__:18s} tau = {law.compute(*state)[0]:9.3f}")


def arm() -> None:
    panda = fj.Model.panda_arm()
    drives = fj.ElasticDrives.uniform(panda.nv, b=0.5, k=5000.0)
    cancel = fj.GravityCancellation(panda, drives)
    fl = fj.FeedbackLinearization(panda, drives, lam=20.0)
    ff = fj.Feedforward(panda, drives)
    z = np.zeros(panda.nv)
    q = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.8])
    # at rest, the motor position that balances gravity: theta = q + K^-1 g(q)
    tau_d, theta_d, _ = ff.compute(q, z, z, z, z)
    print("Panda: feedforward at rest tau_d =", np.round(tau_d, 2))
    print("  gravity cancellation tau_g    =", np.round(cancel.gravity_torque(q, theta_d, z, z), 2))
    print("  feedback linearization tau    =", np.round(fl.compute(q, theta_d, z, z, q, z, z, z, z), 2))


def nonlinear_and_antagonistic() -> None:
    link = fj.Model.single_link()
    cubic = fj.Cubic(100.0, 500.0)
    nl = fj.NonlinearCancellation(link, cubic, B, DQ, DTH)  # law (26)
    print("NonlinearCancellation tau =", nl.compute([0.2], [0.1], [0.0], [0.0], [1.0]),
          "alpha_g =", nl.alpha_g)
    vsa = fj.VsaCancellation(link, cubic, B, DQ, DTH)  # law (39), motors (theta1, theta2)
    tau = vsa.compute([0.0], [0.1, -0.1], [0.0], [0.0, 0.0], [cubic.torque(0.1), -cubic.torque(0.1)])
    print("VsaCancellation tau =", tau, "sigma_t =", vsa.device_stiffness)
    try:
        vsa.compute([0.0], [0.05, 0.05], [0.0], [0.0, 0.0], [0.0, 0.0])
    except fj.SingularError as e:
        print("theta1 = theta2 ->", type(e).__name__ + ":", e)


if __name__ == "__main__":
    single_link_regulation()
    baselines()
    arm()
    nonlinear_and_antagonistic()
