//! Verification of the n-DoF cancellation law (26) for nonlinear flexible joints
//! (Sect. 4 of 000_daacad520e10b47d.txt), `NonlinearCancellation`.
//!
//! The defining property: at any state, with the matched gravity-free twin
//! θ₀ = q − φ₀, θ̇₀ = q̇ − φ̇₀, the link acceleration, jerk and snap of the gravity-loaded plant
//! under τ equal those of the gravity-free plant under τ₀ (q̈ ≙ (28), q⁽³⁾ ≙ (30),
//! q⁽⁴⁾ ≙ (26)). Both sides are computed by nested finite differences of the plant
//! equations (`antagonistic_control_plant.rs`), independently of the controller.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic,
    clippy::too_many_arguments,
    clippy::needless_range_loop,
    clippy::type_complexity,
    missing_docs
)]

#[path = "antagonistic_control_plant.rs"]
mod plant;

use std::sync::Arc;

use flex_ctrl::jet::Real;
use flex_ctrl::{
    Characteristic, CtrlError, Cubic, ElasticDrives, ElasticState, GravityCancellation, Linear,
    NonlinearCancellation, NonlinearJoints, SharedTransmission, Transmission, VsaII,
};
use flex_dyn::{Model, samples};
use plant::{Plant, Rng, fd_step, max_abs, max_diff};

/// Sect. 4.1 / 2.1 data (N·mm): K = 100, K_c = 500, M = 8.333, B = 50, D_q = 0.1,
/// D_θ = 1, m d g₀ = 245.25.
const B: f64 = 50.0;
const DQ: f64 = 0.1;
const DTH: f64 = 1.0;
const MDG0: f64 = 245.25;
const M_LINK: f64 = 8.333;

/// A hardening spring τ_e = Kφ_s sinh(φ/φ_s) — no closed-form inverse, so (28) goes through
/// the warm-started Newton iteration.
struct Sinh {
    k: f64,
    phi_s: f64,
}
impl Characteristic for Sinh {
    const NAME: &'static str = "sinh";
    fn tau_e<T: Real>(&self, phi: T) -> T {
        (phi / self.phi_s).sinh() * (self.k * self.phi_s)
    }
}

fn cubic41() -> Cubic {
    Cubic::new(100.0, 500.0).unwrap()
}

/// Checks the defining property at one state; returns (error, naive error, scale).
fn check_matching(
    ctrl: &mut NonlinearCancellation,
    ts: &[SharedTransmission],
    b: &[f64],
    dth_c: &[f64],
    dq_c: &[f64],
    x: (&[f64], &[f64], &[f64], &[f64]),
    tau0: &[f64],
    h: f64,
) -> (f64, f64, f64) {
    let model = ctrl.model().clone();
    let n = model.nv();
    let (q, th, dq, dth) = x;
    let s = ElasticState {
        q,
        theta: th,
        dq,
        dtheta: dth,
    };
    let tau = ctrl.compute(&s, tau0).unwrap().as_slice().to_vec();
    let phi0 = ctrl.phi0().as_slice().to_vec();
    let dphi0 = ctrl.dphi0().as_slice().to_vec();
    let g = ctrl.gravity().as_slice().to_vec();
    // α_g and τ_g are consistent with τ.
    for i in 0..n {
        let rebuilt = ctrl.gravity_torque()[i] + ctrl.alpha_g()[i] * tau0[i];
        assert!((rebuilt - tau[i]).abs() <= 1e-12 * (1.0 + tau[i].abs()));
    }
    let te = {
        let ts = ts.to_vec();
        move |_i: usize, j: usize, phi: f64| ts[j].torque(phi).unwrap()
    };
    let loaded = Plant::new(
        &model,
        1,
        Box::new(te.clone()),
        b.to_vec(),
        dth_c.to_vec(),
        dq_c.to_vec(),
    );
    let free = loaded.gravity_free(Box::new(te));
    let x = loaded.pack(q, th, dq, dth);
    let th0: Vec<f64> = (0..n).map(|i| q[i] - phi0[i]).collect();
    let dth0: Vec<f64> = (0..n).map(|i| dq[i] - dphi0[i]).collect();
    let x0 = free.pack(q, &th0, dq, &dth0);
    let [a, j, sn] = loaded.link_derivatives(&x, &tau, h);
    let [a0, j0, s0] = free.link_derivatives(&x0, tau0, h);
    // Naive cancellation τ₀ + g(q) for comparison.
    let naive: Vec<f64> = (0..n).map(|i| tau0[i] + g[i]).collect();
    let [_, _, sn_naive] = loaded.link_derivatives(&x, &naive, h);
    let scale = 1.0 + max_abs(&s0).max(max_abs(&sn));
    assert!(
        max_diff(&a, &a0) <= 1e-9 * (1.0 + max_abs(&a0)),
        "q̈: {a:?} vs {a0:?}"
    );
    assert!(
        max_diff(&j, &j0) <= 1e-7 * (1.0 + max_abs(&j0)),
        "q⁽³⁾: {j:?} vs {j0:?}"
    );
    (max_diff(&sn, &s0), max_diff(&sn_naive, &s0), scale)
}

#[test]
fn single_link_cubic_matches_gravity_free_snap() {
    let model = samples::single_link().unwrap();
    let t: SharedTransmission = Arc::new(cubic41());
    let joints = NonlinearJoints::new(vec![t.clone()], &[B], &[DQ], &[DTH]).unwrap();
    let mut ctrl = NonlinearCancellation::new(&model, &joints).unwrap();
    let mut rng = Rng::new(1);
    let mut worst: f64 = 0.0;
    for _ in 0..40 {
        let q = rng.range(-3.0, 3.0);
        let phi = rng.range(-0.3, 0.3);
        let dq = rng.range(-2.0, 2.0);
        let dphi = rng.range(-1.0, 1.0);
        let tau0 = rng.range(-5.0, 5.0);
        let h = fd_step(&model, &[q], 115.0 + 1500.0 * 0.25, B, 0.02);
        let (err, naive, scale) = check_matching(
            &mut ctrl,
            std::slice::from_ref(&t),
            &[B],
            &[DTH],
            &[DQ],
            (&[q], &[q - phi], &[dq], &[dq - dphi]),
            &[tau0],
            h,
        );
        assert!(err <= 1e-7 * scale, "snap error {err} (scale {scale})");
        assert!(
            naive > 1e3 * err.max(1e-9 * scale),
            "naive {naive} err {err}"
        );
        worst = worst.max(err / scale);
        assert_eq!(ctrl.iterations()[0], 0, "closed form for the cubic");
    }
    println!("single link, cubic: worst relative snap mismatch {worst:.2e}");
}

/// UR5 (SI) with one characteristic per joint: cubic on the heavy joints, a sinh spring and
/// a VSA-II characteristic (Newton path), a linear one on the last joint.
fn ur5_set_up() -> (Model, Vec<SharedTransmission>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let model = samples::ur5().unwrap();
    let ts: Vec<SharedTransmission> = vec![
        Arc::new(Cubic::new(4000.0, 4.0e6).unwrap()),
        Arc::new(Cubic::new(5000.0, 5.0e6).unwrap()),
        Arc::new(Sinh {
            k: 3000.0,
            phi_s: 0.02,
        }),
        Arc::new(VsaII::new(8000.0, 1.5).unwrap()), // σ(0) = 1000 N·m/rad
        Arc::new(Sinh {
            k: 800.0,
            phi_s: 0.05,
        }),
        Arc::new(Linear::new(500.0).unwrap()),
    ];
    // B [kg·m²] (reflected rotor inertias), D_q, D_θ [N·m·s/rad].
    let b = vec![0.6, 0.6, 0.4, 0.15, 0.15, 0.1];
    let dq = vec![0.5; 6];
    let dth = vec![1.0; 6];
    (model, ts, b, dq, dth)
}

#[test]
fn ur5_mixed_transmissions_match_gravity_free_snap() {
    let (model, ts, b, dqc, dthc) = ur5_set_up();
    let joints = NonlinearJoints::new(ts.clone(), &b, &dqc, &dthc).unwrap();
    let mut ctrl = NonlinearCancellation::new(&model, &joints).unwrap();
    let mut rng = Rng::new(2);
    let mut worst: f64 = 0.0;
    for _ in 0..12 {
        let q = rng.vec(6, -1.5, 1.5);
        let phi = rng.vec(6, -0.015, 0.015);
        let dq = rng.vec(6, -1.0, 1.0);
        let dphi = rng.vec(6, -0.05, 0.05);
        let tau0 = rng.vec(6, -5.0, 5.0);
        let th: Vec<f64> = (0..6).map(|i| q[i] - phi[i]).collect();
        let dth: Vec<f64> = (0..6).map(|i| dq[i] - dphi[i]).collect();
        let h = fd_step(&model, &q, 2.0e4, 0.1, 0.02);
        let (err, naive, scale) = check_matching(
            &mut ctrl,
            &ts,
            &b,
            &dthc,
            &dqc,
            (&q, &th, &dq, &dth),
            &tau0,
            h,
        );
        assert!(err <= 1e-6 * scale, "snap error {err} (scale {scale})");
        assert!(
            naive > 1e2 * err.max(1e-9 * scale),
            "naive {naive} err {err}"
        );
        worst = worst.max(err / scale);
        let it = ctrl.iterations();
        assert_eq!((it[0], it[1], it[5]), (0, 0, 0), "closed forms");
    }
    println!("UR5, mixed transmissions: worst relative snap mismatch {worst:.2e}");
}

/// The printed (26) for one link, literally.
#[allow(clippy::too_many_arguments)]
fn printed_26(t: &dyn Transmission, q: f64, th: f64, dq: f64, dth: f64, tau0: f64) -> f64 {
    let phi = q - th;
    let dphi = dq - dth;
    let e = t.eval(phi).unwrap();
    let g = MDG0 * q.sin();
    let qdd = -(DQ * dq + g + e.tau) / M_LINK;
    let dg = MDG0 * q.cos() * dq;
    let ddg = MDG0 * (q.cos() * qdd - q.sin() * dq * dq);
    // φ₀ from (28) via the printed real root (after (29)) when cubic, by bisection otherwise.
    let a = g + e.tau;
    let (mut lo, mut hi) = (-1.0, 1.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t.torque(mid).unwrap() < a {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let phi0 = 0.5 * (lo + hi);
    let e0 = t.eval(phi0).unwrap();
    let dphi0 = (e.sigma * dphi + dg) / e0.sigma; // (30)
    let s = e.sigma;
    let s0 = e0.sigma;
    g + DTH / s * dg
        + B / s * ddg
        + (s - s0) / s * ((B + M_LINK) * qdd + (DQ + DTH) * dq)
        + B / s * (e.dsigma * dphi * dphi - e0.dsigma * dphi0 * dphi0)
        + s0 / s * tau0
}

#[test]
fn printed_eq26_equals_n_dof_form_single_link() {
    let model = samples::single_link().unwrap();
    let mut rng = Rng::new(3);
    let sinh = Sinh {
        k: 100.0,
        phi_s: 0.3,
    };
    for (name, t) in [
        ("cubic", Arc::new(cubic41()) as SharedTransmission),
        ("sinh", Arc::new(sinh) as SharedTransmission),
    ] {
        let joints = NonlinearJoints::new(vec![t.clone()], &[B], &[DQ], &[DTH]).unwrap();
        let mut ctrl = NonlinearCancellation::new(&model, &joints).unwrap();
        for _ in 0..200 {
            let q = rng.range(-3.0, 3.0);
            let th = q - rng.range(-0.3, 0.3);
            let dq = rng.range(-3.0, 3.0);
            let dth = dq - rng.range(-1.0, 1.0);
            let tau0 = rng.range(-10.0, 10.0);
            let s = ElasticState {
                q: &[q],
                theta: &[th],
                dq: &[dq],
                dtheta: &[dth],
            };
            let tau = ctrl.compute(&s, &[tau0]).unwrap()[0];
            let lit = printed_26(&*t, q, th, dq, dth, tau0);
            assert!(
                (tau - lit).abs() <= 1e-9 * (1.0 + lit.abs()),
                "{name}: n-DoF {tau} vs printed (26) {lit}"
            );
        }
    }
}

/// σ ≡ K: (26) collapses to (12–13), here on the 7-DoF Panda arm.
#[test]
fn constant_stiffness_reduces_to_eq13_on_panda() {
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    let (b, k, dq_c, dth_c) = (0.5, 5000.0, 0.1, 0.2);
    let joints = NonlinearJoints::uniform(n, Linear::new(k).unwrap(), b, dq_c, dth_c).unwrap();
    let drives = ElasticDrives::uniform(n, b, k, dq_c, dth_c).unwrap();
    let mut nl = NonlinearCancellation::new(&model, &joints).unwrap();
    let mut gc = GravityCancellation::new(&model, &drives).unwrap();
    let mut rng = Rng::new(4);
    for _ in 0..50 {
        let q = rng.vec(n, -2.0, 2.0);
        let th: Vec<f64> = q.iter().map(|x| x - rng.range(-0.01, 0.01)).collect();
        let dq = rng.vec(n, -1.5, 1.5);
        let dth = rng.vec(n, -1.5, 1.5);
        let tau0 = rng.vec(n, -10.0, 10.0);
        let s = ElasticState {
            q: &q,
            theta: &th,
            dq: &dq,
            dtheta: &dth,
        };
        let a = nl.compute(&s, &tau0).unwrap().clone();
        let c = gc.compute(&s, &tau0).unwrap();
        let scale = 1.0 + max_abs(c.as_slice());
        assert!(max_diff(a.as_slice(), c.as_slice()) <= 1e-10 * scale);
        assert!(nl.alpha_g().iter().all(|x| (x - 1.0).abs() < 1e-15));
        // φ₀ = φ + K⁻¹g (10)
        for i in 0..n {
            let expect = q[i] - th[i] + gc.gravity()[i] / k;
            assert!((nl.phi0()[i] - expect).abs() < 1e-12);
        }
    }
}

#[test]
fn newton_is_warm_started_along_a_smooth_trajectory() {
    let model = samples::single_link().unwrap();
    let t = Sinh {
        k: 100.0,
        phi_s: 0.3,
    };
    let joints = NonlinearJoints::uniform(1, t, B, DQ, DTH).unwrap();
    let mut warm = NonlinearCancellation::new(&model, &joints).unwrap();
    let mut cold = NonlinearCancellation::new(&model, &joints).unwrap();
    let (mut it_warm, mut it_cold, steps) = (0usize, 0usize, 2000);
    for k in 0..steps {
        let t = k as f64 * 1e-3;
        let q = 1.2 * (0.7 * t).sin();
        let phi = 0.1 * (1.3 * t).cos();
        let dq = 1.2 * 0.7 * (0.7 * t).cos();
        let dphi = -0.13 * (1.3 * t).sin();
        let s = ElasticState {
            q: &[q],
            theta: &[q - phi],
            dq: &[dq],
            dtheta: &[dq - dphi],
        };
        warm.compute(&s, &[0.3]).unwrap();
        cold.reset();
        cold.compute(&s, &[0.3]).unwrap();
        assert!((warm.phi0()[0] - cold.phi0()[0]).abs() < 1e-12);
        it_warm += warm.iterations()[0];
        it_cold += cold.iterations()[0];
    }
    let mw = it_warm as f64 / steps as f64;
    let mc = it_cold as f64 / steps as f64;
    println!("(28) by Newton: mean iterations warm {mw:.2}, from φ {mc:.2}");
    assert!(mw <= 3.0, "warm start mean {mw}");
    assert!(mw < mc);
}

/// Closed loop, scenario `cubic-cancel` (Sect. 4.1, input of 2.1) for T = 10 s: the gravity-loaded
/// link under (26), evaluated at every RK4 stage, follows the gravity-free twin under
/// τ₀ = sin(0.1πt) started at the matched state (both at rest, q = θ = 0).
#[test]
fn closed_loop_cubic_cancel_follows_twin() {
    let model = samples::single_link().unwrap();
    let t = cubic41();
    let joints = NonlinearJoints::uniform(1, t, B, DQ, DTH).unwrap();
    let mut ctrl = NonlinearCancellation::new(&model, &joints).unwrap();
    let g = |q: f64| MDG0 * q.sin();
    // state [q, θ, q̇, θ̇]
    let mut f_loaded = |x: [f64; 4], time: f64| -> [f64; 4] {
        let tau0 = (0.1 * std::f64::consts::PI * time).sin();
        let s = ElasticState {
            q: &[x[0]],
            theta: &[x[1]],
            dq: &[x[2]],
            dtheta: &[x[3]],
        };
        let tau = ctrl.compute(&s, &[tau0]).unwrap()[0];
        let te = t.torque(x[0] - x[1]).unwrap();
        [
            x[2],
            x[3],
            -(DQ * x[2] + g(x[0]) + te) / M_LINK,
            (tau + te - DTH * x[3]) / B,
        ]
    };
    let f_free = |x: [f64; 4], time: f64| -> [f64; 4] {
        let tau0 = (0.1 * std::f64::consts::PI * time).sin();
        let te = t.torque(x[0] - x[1]).unwrap();
        [
            x[2],
            x[3],
            -(DQ * x[2] + te) / M_LINK,
            (tau0 + te - DTH * x[3]) / B,
        ]
    };
    fn rk4(f: &mut dyn FnMut([f64; 4], f64) -> [f64; 4], x: [f64; 4], t: f64, h: f64) -> [f64; 4] {
        let add = |a: [f64; 4], b: [f64; 4], s: f64| [0, 1, 2, 3].map(|i| a[i] + s * b[i]);
        let k1 = f(x, t);
        let k2 = f(add(x, k1, h / 2.0), t + h / 2.0);
        let k3 = f(add(x, k2, h / 2.0), t + h / 2.0);
        let k4 = f(add(x, k3, h), t + h);
        [0, 1, 2, 3].map(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
    }
    let mut f_free = f_free;
    let (mut x, mut x0) = ([0.0; 4], [0.0; 4]);
    let dt = 1e-4;
    let mut err: f64 = 0.0;
    let mut gap: f64 = 0.0;
    let mut reach: f64 = 0.0;
    for k in 0..100_000 {
        let time = k as f64 * dt;
        x = rk4(&mut f_loaded, x, time, dt);
        x0 = rk4(&mut f_free, x0, time, dt);
        err = err.max((x[0] - x0[0]).abs());
        gap = gap.max((x[1] - x0[1]).abs());
        reach = reach.max(x0[0].abs());
    }
    println!(
        "cubic-cancel, 10 s: max |q0| = {reach:.3}, max |q − q0| = {err:.2e}, \
         max |θ − θ0| = {gap:.2e}"
    );
    assert!(reach > 0.05, "the twin must move");
    assert!(err < 1e-6, "link error {err}");
    assert!(
        gap > 1e-4,
        "motors must differ (gravity is balanced by the spring)"
    );
}

#[test]
fn errors_instead_of_nan() {
    let model = samples::single_link().unwrap();
    let vsa = VsaII::new(800.0, 1.5).unwrap();
    let joints = NonlinearJoints::uniform(1, vsa, B, DQ, DTH).unwrap();
    let mut ctrl = NonlinearCancellation::new(&model, &joints).unwrap();
    let ok = ElasticState {
        q: &[0.3],
        theta: &[0.2],
        dq: &[0.1],
        dtheta: &[0.0],
    };
    assert!(ctrl.compute(&ok, &[1.0]).unwrap()[0].is_finite());
    let nan = ElasticState {
        q: &[f64::NAN],
        ..ok
    };
    assert!(matches!(
        ctrl.compute(&nan, &[1.0]),
        Err(CtrlError::NonFinite { .. })
    ));
    assert!(matches!(
        ctrl.compute(&ok, &[f64::INFINITY]),
        Err(CtrlError::NonFinite { .. })
    ));
    assert!(matches!(
        ctrl.compute(&ok, &[1.0, 2.0]),
        Err(CtrlError::DimensionMismatch { .. })
    ));
    // Deformation outside the VSA-II domain (|φ| < 2 asin(1/C) ≈ 1.46).
    let far = ElasticState {
        theta: &[-1.4],
        ..ok
    };
    assert!(matches!(
        ctrl.compute(&far, &[1.0]),
        Err(CtrlError::OutOfDomain { .. })
    ));
    // (28) without solution inside the domain: g + τ_e(φ) beyond the range of τ_e? The
    // VSA-II range is unbounded, so use a bounded characteristic instead.
    struct Tanh;
    impl Characteristic for Tanh {
        const NAME: &'static str = "tanh";
        fn tau_e<T: Real>(&self, phi: T) -> T {
            phi.tanh() * 10.0
        }
    }
    let joints = NonlinearJoints::uniform(1, Tanh, B, DQ, DTH).unwrap();
    let mut sat = NonlinearCancellation::new(&model, &joints).unwrap();
    let s = ElasticState {
        q: &[1.0],
        theta: &[0.9],
        dq: &[0.0],
        dtheta: &[0.0],
    };
    let r = sat.compute(&s, &[0.0]);
    assert!(matches!(r, Err(CtrlError::NoConvergence { .. })), "{r:?}");
    // Parameters and sizes.
    let t: SharedTransmission = Arc::new(cubic41());
    assert!(matches!(
        NonlinearJoints::new(vec![t.clone()], &[0.0], &[DQ], &[DTH]),
        Err(CtrlError::InvalidParameter { .. })
    ));
    assert!(matches!(
        NonlinearJoints::new(vec![t.clone()], &[B], &[-1.0], &[DTH]),
        Err(CtrlError::InvalidParameter { .. })
    ));
    assert!(matches!(
        NonlinearJoints::new(vec![t.clone()], &[B, B], &[DQ], &[DTH]),
        Err(CtrlError::DimensionMismatch { .. })
    ));
    let two = NonlinearJoints::new(vec![t.clone(), t], &[B; 2], &[DQ; 2], &[DTH; 2]).unwrap();
    assert!(matches!(
        NonlinearCancellation::new(&model, &two),
        Err(CtrlError::DimensionMismatch { .. })
    ));
}
