//! The single elastic joint of the 001 slides ("Single flexible joint example"): the
//! closed-loop polynomial and poles against an independently built state matrix, a
//! time-domain growth rate, the K_P < K boundary, the transfer functions, bad inputs.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::{CtrlError, Sensors, SingleJoint, SingleJointPd, polynomial_roots};
use nalgebra::{Complex, Matrix4, Vector4};

fn damped() -> SingleJoint {
    SingleJoint::new(2.0, 0.5, 100.0)
        .unwrap()
        .with_damping(0.3, 0.1, 0.2)
        .unwrap()
}

fn undamped() -> SingleJoint {
    SingleJoint::new(2.0, 0.5, 100.0).unwrap()
}

/// The closed-loop matrix of x = (q, θ, q̇, θ̇) with q_d = 0, written from the equations of
/// motion and the law directly (not from the module's polynomial).
fn state_matrix(j: &SingleJoint, sensors: Sensors, kp: f64, kd: f64) -> Matrix4<f64> {
    let (m, b, k, d, fq, ft) = (j.m(), j.b(), j.k(), j.d_spring(), j.f_q(), j.f_theta());
    let mut a = Matrix4::zeros();
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    // M q̈ = −K q + K θ − (D + F_q) q̇ + D θ̇
    a[(2, 0)] = -k / m;
    a[(2, 1)] = k / m;
    a[(2, 2)] = -(d + fq) / m;
    a[(2, 3)] = d / m;
    // B θ̈ = K q − K θ + D q̇ − (D + F_θ) θ̇ + τ
    a[(3, 0)] = k / b;
    a[(3, 1)] = -k / b;
    a[(3, 2)] = d / b;
    a[(3, 3)] = -(d + ft) / b;
    // τ = −K_P y_p − K_D y_v: B_in = (0, 0, 0, 1/B), A − B_in K_fb.
    let mut k_fb = [0.0; 4];
    match sensors {
        Sensors::LinkLink => {
            k_fb[0] = kp;
            k_fb[2] = kd;
        }
        Sensors::MotorLink => {
            k_fb[1] = kp;
            k_fb[2] = kd;
        }
        Sensors::LinkMotor => {
            k_fb[0] = kp;
            k_fb[3] = kd;
        }
        Sensors::MotorMotor => {
            k_fb[1] = kp;
            k_fb[3] = kd;
        }
    }
    for (c, g) in k_fb.iter().enumerate() {
        a[(3, c)] -= g / b;
    }
    a
}

fn gain_cases() -> Vec<(f64, f64)> {
    vec![
        (0.0, 0.0),
        (10.0, 1.0),
        (50.0, 5.0),
        (99.0, 20.0),
        (150.0, 3.0),
        (400.0, 40.0),
        (-20.0, 2.0),
        (30.0, -4.0),
        (10.0, 0.0),
        (100.0, 0.0),
        (-50.0, 0.0),
        (500.0, -3.0),
        // Undamped link-link: s⁴ + 250 s² + 50000, where the unshifted Schur iteration stalls.
        (500.0, 0.0),
    ]
}

/// (1) The roots reproduce the polynomial: a₀ Π (s − p_i) = coefficients (1e-9 relative).
#[test]
fn roots_reproduce_the_characteristic_polynomial() {
    for joint in [damped(), undamped()] {
        for sensors in Sensors::ALL {
            for (kp, kd) in gain_cases() {
                let cl = joint.closed_loop(sensors, kp, kd).unwrap();
                let c = cl.coefficients();
                let mut prod = vec![Complex::new(c[0], 0.0)];
                for p in cl.poles() {
                    let mut next = vec![Complex::new(0.0, 0.0); prod.len() + 1];
                    for (i, a) in prod.iter().enumerate() {
                        next[i] += a;
                        next[i + 1] -= a * p;
                    }
                    prod = next;
                }
                let scale = c.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                for (want, got) in c.iter().zip(&prod) {
                    assert!(
                        (got.re - want).abs() <= 1e-9 * scale && got.im.abs() <= 1e-9 * scale,
                        "{sensors:?} kp {kp} kd {kd}: {got} vs {want} ({c:?})"
                    );
                }
            }
        }
    }
}

/// (2) The poles are the eigenvalues of A − B K_fb built here (1e-9 relative).
#[test]
fn poles_are_the_eigenvalues_of_the_closed_loop_state_matrix() {
    for joint in [damped(), undamped()] {
        for sensors in Sensors::ALL {
            for (kp, kd) in gain_cases() {
                let cl = joint.closed_loop(sensors, kp, kd).unwrap();
                let a = state_matrix(&joint, sensors, kp, kd);
                let mut eig: Vec<Complex<f64>> = a.complex_eigenvalues().iter().copied().collect();
                let scale = eig.iter().fold(1.0_f64, |m, z| m.max(z.norm()));
                // Match each pole to its nearest unused eigenvalue (near-ties in the real
                // part make a sorted comparison fragile).
                for p in cl.poles() {
                    let (i, e) = eig
                        .iter()
                        .enumerate()
                        .min_by(|a, b| (a.1 - p).norm().total_cmp(&(b.1 - p).norm()))
                        .map(|(i, e)| (i, *e))
                        .unwrap();
                    eig.remove(i);
                    assert!(
                        (p - e).norm() <= 1e-9 * scale,
                        "{sensors:?} kp {kp} kd {kd}: pole {p} vs eigenvalue {e}"
                    );
                }
            }
        }
    }
}

/// The slides' polynomial for link position + motor velocity without dissipation.
#[test]
fn link_motor_polynomial_is_the_slides_one() {
    let j = undamped();
    let (m, b, k) = (j.m(), j.b(), j.k());
    let (kp, kd) = (40.0, 3.0);
    let c = j
        .characteristic_polynomial(Sensors::LinkMotor, kp, kd)
        .unwrap();
    let want = [b * m, m * kd, (b + m) * k, k * kd, k * kp];
    for (g, w) in c.iter().zip(want) {
        assert!((g - w).abs() <= 1e-12 * w.abs());
    }
}

fn rhs(j: &SingleJoint, law: &SingleJointPd, x: Vector4<f64>) -> Vector4<f64> {
    let (m, b, k, d, fq, ft) = (j.m(), j.b(), j.k(), j.d_spring(), j.f_q(), j.f_theta());
    let tau = law.torque(0.0, [x[0], x[1], x[2], x[3]]).unwrap();
    let (q, th, dq, dth) = (x[0], x[1], x[2], x[3]);
    let ddq = (-fq * dq - d * (dq - dth) - k * (q - th)) / m;
    let ddth = (tau - ft * dth - d * (dth - dq) - k * (th - q)) / b;
    Vector4::new(dq, dth, ddq, ddth)
}

/// RK4 of the closed loop under the module's law; the state at every step.
fn simulate(
    j: &SingleJoint,
    law: &SingleJointPd,
    x0: Vector4<f64>,
    dt: f64,
    n: usize,
) -> Vec<Vector4<f64>> {
    let mut x = x0;
    let mut out = vec![x];
    for _ in 0..n {
        let k1 = rhs(j, law, x);
        let k2 = rhs(j, law, x + k1 * (dt / 2.0));
        let k3 = rhs(j, law, x + k2 * (dt / 2.0));
        let k4 = rhs(j, law, x + k3 * dt);
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
        out.push(x);
    }
    out
}

/// (3) Unstable link position + motor velocity with K_P = 2K: the measured growth rate of
/// |x| is the rightmost pole's real part (1 %); the window spans whole half-periods of the
/// dominant pair, over which |Re(v e^{jωt})| is periodic.
#[test]
fn growth_rate_of_an_unstable_loop_is_the_rightmost_real_part() {
    let j = damped();
    let (sensors, kp, kd) = (Sensors::LinkMotor, 2.0 * j.k(), 2.0);
    let cl = j.closed_loop(sensors, kp, kd).unwrap();
    assert!(!cl.is_stable());
    let p = cl.rightmost_pole();
    assert!(p.re > 0.0);
    let law = SingleJointPd::new(sensors, kp, kd).unwrap();
    let dt = 1e-4;
    // Time for the dominant mode to dominate: until the next mode is e^-18.4 ≈ 1e-8 smaller
    // relative to it.
    let next = if p.im == 0.0 {
        cl.poles()[1]
    } else {
        cl.poles()[2]
    };
    let gap = p.re - next.re;
    let t1 = (18.4 / gap).max(1.0);
    let window = if p.im.abs() > 0.0 {
        let half = core::f64::consts::PI / p.im.abs();
        half * (2.0 / half).ceil()
    } else {
        2.0
    };
    let n1 = (t1 / dt).round() as usize;
    let n2 = ((t1 + window) / dt).round() as usize;
    let traj = simulate(&j, &law, Vector4::new(0.01, 0.0, 0.0, 0.0), dt, n2);
    let (a, b) = (traj[n1].norm(), traj[n2].norm());
    let rate = (b / a).ln() / ((n2 - n1) as f64 * dt);
    let rel = (rate - p.re).abs() / p.re;
    println!(
        "growth: pole {p}, measured {rate:.6} (rel {rel:.2e}), t1 {t1:.3}, window {window:.4}"
    );
    assert!(rel < 0.01, "measured {rate} vs pole {}", p.re);
}

/// (3b) A stable loop (motor position + motor velocity) converges.
#[test]
fn stable_loop_converges() {
    let j = damped();
    let (sensors, kp, kd) = (Sensors::MotorMotor, 50.0, 5.0);
    let cl = j.closed_loop(sensors, kp, kd).unwrap();
    assert!(cl.is_stable());
    let law = SingleJointPd::new(sensors, kp, kd).unwrap();
    let x0 = Vector4::new(0.1, 0.05, 0.0, 0.0);
    let t = 12.0 / -cl.spectral_abscissa();
    let dt = 1e-4;
    let traj = simulate(&j, &law, x0, dt, (t / dt).round() as usize);
    let last = traj.last().unwrap().norm();
    println!(
        "stable: abscissa {}, |x| {} -> {last:e} after {t:.3} s",
        cl.spectral_abscissa(),
        x0.norm()
    );
    assert!(last < 1e-3 * x0.norm());
}

/// (4) Link position + motor velocity without dissipation: the verdict flips at K_P = K
/// (Routh–Hurwitz: M² K K_D² (K − K_P) > 0), found by a scan then bisection.
#[test]
fn link_motor_boundary_is_kp_equal_k() {
    let j = undamped();
    let kd = 5.0;
    let stable = |kp: f64| {
        j.closed_loop(Sensors::LinkMotor, kp, kd)
            .unwrap()
            .is_stable()
    };
    let grid: Vec<f64> = (1..=40).map(|i| f64::from(i) * 0.05 * j.k()).collect();
    let flips: Vec<usize> = grid
        .windows(2)
        .enumerate()
        .filter(|(_, w)| stable(w[0]) != stable(w[1]))
        .map(|(i, _)| i)
        .collect();
    assert_eq!(flips.len(), 1, "one flip on the scan");
    let (mut lo, mut hi) = (grid[flips[0]], grid[flips[0] + 1]);
    assert!(stable(lo) && !stable(hi));
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let found = 0.5 * (lo + hi);
    let rel = (found - j.k()).abs() / j.k();
    println!(
        "boundary: found K_P = {found:.9} vs K = {} (rel {rel:.2e})",
        j.k()
    );
    assert!(rel < 1e-6);
    // Below the boundary stable for any K_D > 0, above unstable; K_D ≤ 0 never stable.
    for kd in [0.1, 1.0, 30.0] {
        assert!(
            j.closed_loop(Sensors::LinkMotor, 0.9 * j.k(), kd)
                .unwrap()
                .is_stable()
        );
        assert!(
            !j.closed_loop(Sensors::LinkMotor, 1.1 * j.k(), kd)
                .unwrap()
                .is_stable()
        );
    }
    assert!(
        !j.closed_loop(Sensors::LinkMotor, 0.5 * j.k(), -1.0)
            .unwrap()
            .is_stable()
    );
    // At the boundary the poles include ±j √(K/M) (the locked frequency).
    let cl = j.closed_loop(Sensors::LinkMotor, j.k(), kd).unwrap();
    let w = (j.k() / j.m()).sqrt();
    assert!(
        cl.poles()
            .iter()
            .any(|p| (p - Complex::new(0.0, w)).norm() < 1e-6 * w)
    );
}

/// The slides' other verdicts without dissipation: link velocity never stabilizes; motor
/// position + motor velocity is stable iff K_P > 0 and K_D > 0.
#[test]
fn slides_verdicts_without_dissipation() {
    let j = undamped();
    for kp in [-50.0, 1.0, 10.0, 99.0, 100.0, 500.0] {
        for kd in [-3.0, 0.0, 0.5, 5.0, 50.0] {
            assert!(
                !j.closed_loop(Sensors::LinkLink, kp, kd)
                    .unwrap()
                    .is_stable()
            );
            assert!(
                !j.closed_loop(Sensors::MotorLink, kp, kd)
                    .unwrap()
                    .is_stable()
            );
            let mm = j
                .closed_loop(Sensors::MotorMotor, kp, kd)
                .unwrap()
                .is_stable();
            assert_eq!(mm, kp > 0.0 && kd > 0.0, "motor-motor kp {kp} kd {kd}");
        }
    }
}

/// The transfer functions are the slides' ones.
#[test]
fn transfer_functions_match_the_slides() {
    let j = damped();
    let (m, b, k, d, fq, ft) = (j.m(), j.b(), j.k(), j.d_spring(), j.f_q(), j.f_theta());
    let den = [
        m * b,
        m * (d + ft) + b * (d + fq),
        (m + b) * k + (fq + ft) * d + fq * ft,
        (fq + ft) * k,
        0.0,
    ];
    let th = j.theta_over_tau();
    let q = j.q_over_tau();
    assert_eq!(th.numerator, vec![m, d + fq, k]);
    assert_eq!(q.numerator, vec![d, k]);
    for tf in [&th, &q] {
        assert_eq!(tf.denominator.len(), 5);
        for (g, w) in tf.denominator.iter().zip(den) {
            assert!((g - w).abs() <= 1e-12 * w.abs().max(1.0));
        }
    }
    // Without dissipation: double pole at 0, poles ±j√((M+B)K/(MB)), zeros ±j√(K/M).
    let u = undamped();
    let poles = u.theta_over_tau().poles().unwrap();
    let wp = ((u.m() + u.b()) * u.k() / (u.m() * u.b())).sqrt();
    assert_eq!(poles.iter().filter(|p| p.norm() == 0.0).count(), 2);
    assert!(
        poles
            .iter()
            .any(|p| (p - Complex::new(0.0, wp)).norm() < 1e-9 * wp)
    );
    let zeros = u.theta_over_tau().zeros().unwrap();
    let wz = (u.k() / u.m()).sqrt();
    assert!(
        zeros
            .iter()
            .all(|z| (z.re.abs() < 1e-9 * wz) && (z.im.abs() - wz).abs() < 1e-9 * wz)
    );
    assert!(u.q_over_tau().zeros().unwrap().is_empty());
}

/// A badly scaled polynomial: roots 1e-3, 1, 1e3, 1e5.
#[test]
fn polynomial_roots_of_spread_roots() {
    let r = [1e5, 1e3, 1.0, 1e-3];
    let mut c = vec![1.0];
    for ri in r {
        let mut next = vec![0.0; c.len() + 1];
        for (i, a) in c.iter().enumerate() {
            next[i] += a;
            next[i + 1] -= a * ri;
        }
        c = next;
    }
    let roots = polynomial_roots(&c).unwrap();
    for (got, want) in roots.iter().zip(r) {
        assert!(
            (got.re - want).abs() <= 1e-9 * want && got.im.abs() <= 1e-9 * want,
            "{got} vs {want}"
        );
    }
}

/// Polynomials with roots symmetric about the imaginary axis (where an unshifted Schur
/// iteration on the companion matrix can stall): s⁴ + 5 s² + 4 = (s² + 1)(s² + 4) and
/// s⁴ − 5 s² + 4 = (s² − 1)(s² − 4).
#[test]
fn polynomial_roots_of_even_polynomials() {
    for (c, want) in [
        (
            [1.0, 0.0, 5.0, 0.0, 4.0],
            [
                Complex::new(0.0, 2.0),
                Complex::new(0.0, 1.0),
                Complex::new(0.0, -1.0),
                Complex::new(0.0, -2.0),
            ],
        ),
        (
            [1.0, 0.0, -5.0, 0.0, 4.0],
            [
                Complex::new(2.0, 0.0),
                Complex::new(1.0, 0.0),
                Complex::new(-1.0, 0.0),
                Complex::new(-2.0, 0.0),
            ],
        ),
    ] {
        let mut roots = polynomial_roots(&c).unwrap();
        for w in want {
            let (i, _) = roots
                .iter()
                .enumerate()
                .min_by(|a, b| (a.1 - w).norm().total_cmp(&(b.1 - w).norm()))
                .unwrap();
            let r = roots.remove(i);
            assert!((r - w).norm() < 1e-12, "{r} vs {w}");
        }
    }
}

/// (5) Bad inputs give errors.
#[test]
fn bad_inputs_are_errors() {
    let bad = [0.0, -1.0, f64::NAN, f64::INFINITY];
    for v in bad {
        assert!(matches!(
            SingleJoint::new(v, 1.0, 1.0),
            Err(CtrlError::InvalidParameter { .. })
        ));
        assert!(matches!(
            SingleJoint::new(1.0, v, 1.0),
            Err(CtrlError::InvalidParameter { .. })
        ));
        assert!(matches!(
            SingleJoint::new(1.0, 1.0, v),
            Err(CtrlError::InvalidParameter { .. })
        ));
    }
    let j = undamped();
    for v in [-1e-9, f64::NAN, f64::NEG_INFINITY] {
        assert!(j.with_damping(v, 0.0, 0.0).is_err());
        assert!(j.with_damping(0.0, v, 0.0).is_err());
        assert!(j.with_damping(0.0, 0.0, v).is_err());
    }
    assert!(j.with_damping(0.0, 0.0, 0.0).is_ok());
    for v in [f64::NAN, f64::INFINITY] {
        assert!(matches!(
            j.closed_loop(Sensors::LinkMotor, v, 1.0),
            Err(CtrlError::InvalidParameter { .. })
        ));
        assert!(j.closed_loop(Sensors::LinkMotor, 1.0, v).is_err());
        assert!(
            j.characteristic_polynomial(Sensors::MotorMotor, v, 1.0)
                .is_err()
        );
        assert!(SingleJointPd::new(Sensors::LinkLink, v, 1.0).is_err());
        assert!(SingleJointPd::new(Sensors::LinkLink, 1.0, v).is_err());
        let law = SingleJointPd::new(Sensors::LinkLink, 1.0, 1.0).unwrap();
        assert!(matches!(
            law.torque(v, [0.0; 4]),
            Err(CtrlError::NonFinite { .. })
        ));
        assert!(matches!(
            law.torque(0.0, [0.0, v, 0.0, 0.0]),
            Err(CtrlError::NonFinite { .. })
        ));
        assert!(polynomial_roots(&[1.0, v]).is_err());
    }
    // Overflowing gains: the polynomial is not finite.
    assert!(j.closed_loop(Sensors::LinkMotor, f64::MAX, 1.0).is_err());
    assert!(polynomial_roots(&[]).is_err());
    assert!(polynomial_roots(&[0.0, 0.0]).is_err());
    assert_eq!(
        polynomial_roots(&[0.0, 2.0, -4.0]).unwrap(),
        vec![Complex::new(2.0, 0.0)]
    );
    assert_eq!(polynomial_roots(&[3.0]).unwrap(), vec![]);
    assert_eq!(polynomial_roots(&[2.0, 0.0, 0.0]).unwrap().len(), 2);
    // The law picks its sensors.
    let x = [1.0, 2.0, 3.0, 4.0];
    let tau = |s| {
        SingleJointPd::new(s, 10.0, 1.0)
            .unwrap()
            .torque(0.5, x)
            .unwrap()
    };
    assert_eq!(tau(Sensors::LinkLink), 10.0 * (0.5 - 1.0) - 3.0);
    assert_eq!(tau(Sensors::MotorLink), 10.0 * (0.5 - 2.0) - 3.0);
    assert_eq!(tau(Sensors::LinkMotor), 10.0 * (0.5 - 1.0) - 4.0);
    assert_eq!(tau(Sensors::MotorMotor), 10.0 * (0.5 - 2.0) - 4.0);
}
