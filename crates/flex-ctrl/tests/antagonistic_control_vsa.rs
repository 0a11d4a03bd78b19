//! Verification of the n-DoF VSA cancellation law (39) (Sect. 5 of 000_daacad520e10b47d.txt),
//! `VsaCancellation`.
//!
//! Defining property: with the matched gravity-free twin θ_i0 = q − φ_i0, θ̇_i0 = q̇ − φ̇_i0,
//! the link acceleration, jerk and snap and the device stiffness σ_t with its first two
//! derivatives of the gravity-loaded plant under (τ₁, τ₂) equal those of the gravity-free
//! plant under (τ₁₀, τ₂₀) — computed by nested finite differences of the plant equations
//! (`antagonistic_control_plant.rs`), independently of the controller.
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

use flex_ctrl::{
    AntagonisticState, CtrlError, Cubic, SharedTransmission, Transmission, VsaCancellation, VsaII,
    VsaJoints, antagonistic_residual, solve_antagonistic,
};
use flex_dyn::{Model, samples};
use plant::{Plant, Rng, balance_shift, fd_step, max_abs, max_diff};

const B: f64 = 50.0;
const DQ: f64 = 0.1;
const DTH: f64 = 1.0;
const MDG0: f64 = 245.25;
const M_LINK: f64 = 8.333;

fn cubic41() -> Cubic {
    Cubic::new(100.0, 500.0).unwrap()
}

struct Sample {
    q: Vec<f64>,
    th: Vec<f64>,
    dq: Vec<f64>,
    dth: Vec<f64>,
    tau0: Vec<f64>,
}

/// A random state near a pre-charged (±p) static balance of gravity, perturbed.
fn random_state(
    model: &Model,
    ts: &[SharedTransmission],
    p: f64,
    q_range: f64,
    dev: f64,
    rate: f64,
    rng: &mut Rng,
) -> Sample {
    let n = model.nv();
    let q = rng.vec(n, -q_range, q_range);
    let mut data = flex_dyn::Data::new(model);
    let g = flex_dyn::gravity(model, &mut data, &q).unwrap().clone();
    let mut th = vec![0.0; 2 * n];
    for j in 0..n {
        let d = balance_shift(&*ts[j], p, g[j]);
        th[j] = q[j] - (p + d + rng.range(-dev, dev));
        th[n + j] = q[j] - (-p + d + rng.range(-dev, dev));
    }
    let dq = rng.vec(n, -rate, rate);
    let dth: Vec<f64> = (0..2 * n)
        .map(|k| dq[k % n] - rng.range(-0.3 * rate, 0.3 * rate))
        .collect();
    let tau0 = rng.vec(2 * n, -2.0, 2.0);
    Sample {
        q,
        th,
        dq,
        dth,
        tau0,
    }
}

struct Errors {
    snap: f64,
    snap_scale: f64,
    naive: f64,
    ddsigma: f64,
    ddsigma_scale: f64,
}

fn check_matching(
    ctrl: &mut VsaCancellation,
    ts: &[SharedTransmission],
    b: &[f64],
    dth_c: &[f64],
    dq_c: &[f64],
    x: &Sample,
    h: f64,
) -> Errors {
    let model = ctrl.model().clone();
    let n = model.nv();
    let s = AntagonisticState {
        q: &x.q,
        theta: &x.th,
        dq: &x.dq,
        dtheta: &x.dth,
    };
    let tau = ctrl.compute(&s, &x.tau0).unwrap().as_slice().to_vec();
    for j in 0..n {
        assert!(
            ctrl.residuals()[j] < 1e-12,
            "residual of (40) {}",
            ctrl.residuals()[j]
        );
        // Independent residual of (40).
        let a1 = ts[j].torque(x.q[j] - x.th[j]).unwrap()
            + ts[j].torque(x.q[j] - x.th[n + j]).unwrap()
            + ctrl.gravity()[j];
        let st = ts[j].stiffness(x.q[j] - x.th[j]).unwrap()
            + ts[j].stiffness(x.q[j] - x.th[n + j]).unwrap();
        let r = antagonistic_residual(&*ts[j], ctrl.phi0()[j], ctrl.phi0()[n + j], a1, st).unwrap();
        assert!(r.0.hypot(r.1) < 1e-12, "{r:?}");
    }
    let phi0 = ctrl.phi0().as_slice().to_vec();
    let dphi0 = ctrl.dphi0().as_slice().to_vec();
    let g = ctrl.gravity().as_slice().to_vec();
    let te = {
        let ts = ts.to_vec();
        move |_i: usize, j: usize, phi: f64| ts[j].torque(phi).unwrap()
    };
    let loaded = Plant::new(
        &model,
        2,
        Box::new(te.clone()),
        b.to_vec(),
        dth_c.to_vec(),
        dq_c.to_vec(),
    );
    let free = loaded.gravity_free(Box::new(te));
    let xl = loaded.pack(&x.q, &x.th, &x.dq, &x.dth);
    let th0: Vec<f64> = (0..2 * n).map(|k| x.q[k % n] - phi0[k]).collect();
    let dth0: Vec<f64> = (0..2 * n).map(|k| x.dq[k % n] - dphi0[k]).collect();
    let x0 = free.pack(&x.q, &th0, &x.dq, &dth0);
    let [a, j, sn] = loaded.link_derivatives(&xl, &tau, h);
    let [a0, j0, s0] = free.link_derivatives(&x0, &x.tau0, h);
    assert!(
        max_diff(&a, &a0) <= 1e-9 * (1.0 + max_abs(&a0)),
        "q̈ {a:?} {a0:?}"
    );
    assert!(
        max_diff(&j, &j0) <= 1e-7 * (1.0 + max_abs(&j0)),
        "q⁽³⁾ {j:?} {j0:?}"
    );
    // Device stiffness σ_t(x) = σ(q − θ₁) + σ(q − θ₂) per joint.
    let sigma_t = |x: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|jj| {
                ts[jj].stiffness(x[jj] - x[n + jj]).unwrap()
                    + ts[jj].stiffness(x[jj] - x[2 * n + jj]).unwrap()
            })
            .collect()
    };
    let [y, dy, ddy] = loaded.output_derivatives(&sigma_t, &xl, &tau, h);
    let [y0, dy0, ddy0] = free.output_derivatives(&sigma_t, &x0, &x.tau0, h);
    assert!(
        max_diff(&y, &y0) <= 1e-10 * max_abs(&y0),
        "σ_t {y:?} {y0:?}"
    );
    assert!(
        max_diff(&dy, &dy0) <= 1e-7 * (1.0 + max_abs(&dy0)),
        "σ̇_t {dy:?} {dy0:?}"
    );
    // Naive torques τ₀ + g/2 per motor, for comparison.
    let naive: Vec<f64> = (0..2 * n).map(|k| x.tau0[k] + 0.5 * g[k % n]).collect();
    let [_, _, sn_naive] = loaded.link_derivatives(&xl, &naive, h);
    Errors {
        snap: max_diff(&sn, &s0),
        snap_scale: 1.0 + max_abs(&s0).max(max_abs(&sn)),
        naive: max_diff(&sn_naive, &s0),
        ddsigma: max_diff(&ddy, &ddy0),
        ddsigma_scale: 1.0 + max_abs(&ddy0).max(max_abs(&ddy)),
    }
}

fn single_link_joints(t: SharedTransmission) -> VsaJoints {
    VsaJoints::new(vec![t], &[B, B], &[DQ], &[DTH, DTH]).unwrap()
}

#[test]
fn single_link_cubic_matches_gravity_free() {
    let model = samples::single_link().unwrap();
    let t: SharedTransmission = Arc::new(cubic41());
    let ts = vec![t.clone()];
    let mut rng = Rng::new(11);
    let mut worst: (f64, f64) = (0.0, 0.0);
    for _ in 0..30 {
        // a fresh controller each time: the branch is chosen from the measured state
        let mut ctrl = VsaCancellation::new(&model, &single_link_joints(t.clone())).unwrap();
        let x = random_state(&model, &ts, 0.3, 0.3, 0.02, 1.0, &mut rng);
        let h = fd_step(&model, &x.q, 2.0 * 100.0 + 3.0 * 500.0 * 0.5, B, 0.02);
        let e = check_matching(&mut ctrl, &ts, &[B, B], &[DTH, DTH], &[DQ], &x, h);
        assert!(
            e.snap <= 1e-7 * e.snap_scale,
            "snap {} / {}",
            e.snap,
            e.snap_scale
        );
        assert!(e.ddsigma <= 1e-7 * e.ddsigma_scale, "σ̈_t {}", e.ddsigma);
        assert!(e.naive > 1e3 * e.snap.max(1e-9 * e.snap_scale));
        worst.0 = worst.0.max(e.snap / e.snap_scale);
        worst.1 = worst.1.max(e.ddsigma / e.ddsigma_scale);
    }
    println!(
        "single link VSA cubic: worst relative mismatch q⁽⁴⁾ {:.2e}, σ̈_t {:.2e}",
        worst.0, worst.1
    );
}

#[test]
fn single_link_vsa2_matches_gravity_free() {
    // Sect. 5.2: VSA-II with C = 1.5, K = 800 N·mm/rad, pre-charge 0.3 rad.
    let model = samples::single_link().unwrap();
    let t: SharedTransmission = Arc::new(VsaII::new(800.0, 1.5).unwrap());
    let ts = vec![t.clone()];
    let mut rng = Rng::new(12);
    let mut worst: f64 = 0.0;
    for _ in 0..30 {
        let mut ctrl = VsaCancellation::new(&model, &single_link_joints(t.clone())).unwrap();
        let x = random_state(&model, &ts, 0.3, 0.3, 0.02, 1.0, &mut rng);
        let h = fd_step(&model, &x.q, 800.0, B, 0.02);
        let e = check_matching(&mut ctrl, &ts, &[B, B], &[DTH, DTH], &[DQ], &x, h);
        assert!(
            e.snap <= 1e-7 * e.snap_scale,
            "snap {} / {}",
            e.snap,
            e.snap_scale
        );
        assert!(e.ddsigma <= 1e-6 * e.ddsigma_scale, "σ̈_t {}", e.ddsigma);
        worst = worst.max(e.snap / e.snap_scale);
    }
    println!("single link VSA-II: worst relative q⁽⁴⁾ mismatch {worst:.2e}");
}

/// The Panda arm (7 joints, SI) with an antagonistic cubic VSA at every joint:
/// K = 300 N·m/rad, K_c = 3·10⁴ N·m/rad³ (σ(±0.1) = 1200 N·m/rad), B = 0.2 kg·m² per motor,
/// different motor damping on the two sides, pre-charge ±0.1 rad.
fn panda_set_up() -> (Model, Vec<SharedTransmission>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    let t: SharedTransmission = Arc::new(Cubic::new(300.0, 3.0e4).unwrap());
    let mut b = vec![0.2; 2 * n];
    b[n] = 0.25; // a different second motor on joint 1
    let mut dth = vec![0.5; n];
    dth.extend(vec![0.3; n]);
    (model, vec![t; n], b, dth, vec![0.1; n])
}

#[test]
fn panda_vsa_matches_gravity_free() {
    let (model, ts, b, dth, dq) = panda_set_up();
    let joints = VsaJoints::new(ts.clone(), &b, &dq, &dth).unwrap();
    let mut rng = Rng::new(13);
    let mut worst: f64 = 0.0;
    for _ in 0..8 {
        let mut ctrl = VsaCancellation::new(&model, &joints).unwrap();
        let x = random_state(&model, &ts, 0.1, 1.5, 0.005, 0.5, &mut rng);
        let h = fd_step(&model, &x.q, 5000.0, 0.2, 0.02);
        let e = check_matching(&mut ctrl, &ts, &b, &dth, &dq, &x, h);
        assert!(
            e.snap <= 1e-6 * e.snap_scale,
            "snap {} / {}",
            e.snap,
            e.snap_scale
        );
        assert!(e.ddsigma <= 1e-6 * e.ddsigma_scale, "σ̈_t {}", e.ddsigma);
        assert!(e.naive > 1e2 * e.snap.max(1e-9 * e.snap_scale));
        worst = worst.max(e.snap / e.snap_scale);
    }
    println!("Panda VSA: worst relative q⁽⁴⁾ mismatch {worst:.2e}");
}

/// The printed (39) for one joint (B₁ = B₂ = B), with (φ₁₀, φ₂₀) and rates as printed.
fn printed_39(t: &dyn Transmission, x: &Sample, phi0_guess: (f64, f64)) -> (f64, f64) {
    let (q, dq) = (x.q[0], x.dq[0]);
    let (phi1, phi2) = (q - x.th[0], q - x.th[1]);
    let (dphi1, dphi2) = (dq - x.dth[0], dq - x.dth[1]);
    let e1 = t.eval(phi1).unwrap();
    let e2 = t.eval(phi2).unwrap();
    let g = MDG0 * q.sin();
    let qdd = -(DQ * dq + g + e1.tau + e2.tau) / M_LINK;
    let dg = MDG0 * q.cos() * dq;
    let ddg = MDG0 * (q.cos() * qdd - q.sin() * dq * dq);
    let sol = solve_antagonistic(t, e1.tau + e2.tau + g, e1.sigma + e2.sigma, phi0_guess).unwrap();
    let e10 = t.eval(sol.phi10).unwrap();
    let e20 = t.eval(sol.phi20).unwrap();
    let inv = |m: [[f64; 2]; 2], v: (f64, f64)| {
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        (
            (m[1][1] * v.0 - m[0][1] * v.1) / det,
            (m[0][0] * v.1 - m[1][0] * v.0) / det,
        )
    };
    let a = [[e1.sigma, e2.sigma], [e1.dsigma, e2.dsigma]];
    let a0 = [[e10.sigma, e20.sigma], [e10.dsigma, e20.dsigma]];
    let (dphi10, dphi20) = inv(
        a0,
        (
            e1.sigma * dphi1 + e2.sigma * dphi2 + dg,
            e1.dsigma * dphi1 + e2.dsigma * dphi2,
        ),
    );
    let (dth10, dth20) = (dq - dphi10, dq - dphi20);
    let v0 = (
        x.tau0[0] + e10.tau - DTH * dth10,
        x.tau0[1] + e20.tau - DTH * dth20,
    );
    let w = (
        a0[0][0] * v0.0
            + a0[0][1] * v0.1
            + B * (ddg + e1.dsigma * dphi1 * dphi1 - e10.dsigma * dphi10 * dphi10
                + e2.dsigma * dphi2 * dphi2
                - e20.dsigma * dphi20 * dphi20),
        a0[1][0] * v0.0
            + a0[1][1] * v0.1
            + B * ((e1.dsigma - e10.dsigma + e2.dsigma - e20.dsigma) * qdd
                + e1.ddsigma * dphi1 * dphi1
                - e10.ddsigma * dphi10 * dphi10
                + e2.ddsigma * dphi2 * dphi2
                - e20.ddsigma * dphi20 * dphi20),
    );
    let u = inv(a, w);
    (DTH * x.dth[0] - e1.tau + u.0, DTH * x.dth[1] - e2.tau + u.1)
}

#[test]
fn printed_eq39_equals_n_dof_form_single_link() {
    let model = samples::single_link().unwrap();
    let t: SharedTransmission = Arc::new(cubic41());
    let mut rng = Rng::new(14);
    for _ in 0..200 {
        let mut ctrl = VsaCancellation::new(&model, &single_link_joints(t.clone())).unwrap();
        let x = random_state(
            &model,
            std::slice::from_ref(&t),
            0.3,
            0.3,
            0.03,
            2.0,
            &mut rng,
        );
        let s = AntagonisticState {
            q: &x.q,
            theta: &x.th,
            dq: &x.dq,
            dtheta: &x.dth,
        };
        let tau = ctrl.compute(&s, &x.tau0).unwrap().clone();
        let lit = printed_39(&*t, &x, (ctrl.phi0()[0], ctrl.phi0()[1]));
        let scale = 1.0 + lit.0.abs().max(lit.1.abs());
        assert!(
            (tau[0] - lit.0).abs() <= 1e-9 * scale,
            "{} vs {}",
            tau[0],
            lit.0
        );
        assert!(
            (tau[1] - lit.1).abs() <= 1e-9 * scale,
            "{} vs {}",
            tau[1],
            lit.1
        );
    }
}

/// Fig. 6: K = 100, K_c = 500, a₁ = 10, σ_t = 220 → (φ₁₀, φ₂₀) = (0.1136, −0.0209).
#[test]
fn fig6_numbers_from_a_state() {
    let model = samples::single_link().unwrap();
    let c = cubic41();
    let t: SharedTransmission = Arc::new(c);
    let q: f64 = 0.02;
    let g = MDG0 * q.sin();
    // Measured deformations with τ_e(φ₁) + τ_e(φ₂) = 10 − g and σ(φ₁) + σ(φ₂) = 220.
    let m = solve_antagonistic(&c, 10.0 - g, 220.0, (0.1, -0.05)).unwrap();
    for swap in [false, true] {
        let (p1, p2) = if swap {
            (m.phi20, m.phi10)
        } else {
            (m.phi10, m.phi20)
        };
        let th = [q - p1, q - p2];
        let s = AntagonisticState {
            q: &[q],
            theta: &th,
            dq: &[0.3],
            dtheta: &[0.1, -0.2],
        };
        let mut ctrl = VsaCancellation::new(&model, &single_link_joints(t.clone())).unwrap();
        ctrl.compute(&s, &[0.0, 0.0]).unwrap();
        let a1 = c.torque(p1).unwrap() + c.torque(p2).unwrap() + g;
        assert!((a1 - 10.0).abs() < 1e-12);
        assert!((ctrl.device_stiffness()[0] - 220.0).abs() < 1e-12);
        let r = |x: f64| (x * 1e4).round() / 1e4;
        let pair = (r(ctrl.phi0()[0]), r(ctrl.phi0()[1]));
        println!("state {:?}: (φ10, φ20) = {:?}", th, ctrl.phi0().as_slice());
        // the branch follows the ordering of the measured deformations
        let expect = if p1 > p2 {
            (0.1136, -0.0209)
        } else {
            (-0.0209, 0.1136)
        };
        assert_eq!(pair, expect);
        assert!(ctrl.residuals()[0] < 1e-12);
    }
}

#[test]
fn equal_motor_positions_are_singular() {
    let model = samples::single_link().unwrap();
    let t: SharedTransmission = Arc::new(cubic41());
    let mut ctrl = VsaCancellation::new(&model, &single_link_joints(t)).unwrap();
    let bad = AntagonisticState {
        q: &[0.1],
        theta: &[0.05, 0.05],
        dq: &[0.0],
        dtheta: &[0.0, 0.0],
    };
    // cold
    assert!(matches!(
        ctrl.compute(&bad, &[0.0, 0.0]),
        Err(CtrlError::Singular { .. })
    ));
    // warm: a regular state first, then θ₁ = θ₂
    let good = AntagonisticState {
        q: &[0.0],
        theta: &[-0.1, 0.1],
        dq: &[0.0],
        dtheta: &[0.0, 0.0],
    };
    let tau = ctrl.compute(&good, &[1.0, -1.0]).unwrap();
    assert!(tau.iter().all(|x| x.is_finite()));
    assert!(matches!(
        ctrl.compute(&bad, &[0.0, 0.0]),
        Err(CtrlError::Singular { .. })
    ));
    // linear transmissions: 𝒜 is always singular (σ′ ≡ 0)
    let lin: SharedTransmission = Arc::new(flex_ctrl::Linear::new(100.0).unwrap());
    let mut ctrl = VsaCancellation::new(&model, &single_link_joints(lin)).unwrap();
    assert!(matches!(
        ctrl.compute(&good, &[0.0, 0.0]),
        Err(CtrlError::Singular { .. })
    ));
}

/// Smooth trajectory at 1 kHz: mean Newton iterations per joint solve ≤ 3 (DESIGN §7).
fn warm_start_run(
    model: &Model,
    joints: &VsaJoints,
    ts: &[SharedTransmission],
    p: f64,
    amplitude: f64,
) -> (f64, f64) {
    let n = model.nv();
    let mut warm = VsaCancellation::new(model, joints).unwrap();
    let mut cold = VsaCancellation::new(model, joints).unwrap();
    let mut data = flex_dyn::Data::new(model);
    let (mut it_cold, mut count) = (0usize, 0usize);
    for k in 0..3000 {
        let t = k as f64 * 1e-3;
        let q: Vec<f64> = (0..n)
            .map(|j| amplitude * (0.5 * t + j as f64).sin())
            .collect();
        let dq: Vec<f64> = (0..n)
            .map(|j| 0.5 * amplitude * (0.5 * t + j as f64).cos())
            .collect();
        let g = flex_dyn::gravity(model, &mut data, &q).unwrap().clone();
        let mut th = vec![0.0; 2 * n];
        let mut dth = vec![0.0; 2 * n];
        for j in 0..n {
            let d = balance_shift(&*ts[j], p, g[j]);
            let w = 0.01 * (2.0 * t + j as f64).sin();
            th[j] = q[j] - (p + d + w);
            th[n + j] = q[j] - (-p + d - 0.5 * w);
            dth[j] = dq[j] - 0.02 * (2.0 * t + j as f64).cos();
            dth[n + j] = dq[j] + 0.01 * (2.0 * t + j as f64).cos();
        }
        let s = AntagonisticState {
            q: &q,
            theta: &th,
            dq: &dq,
            dtheta: &dth,
        };
        let tau0 = vec![0.1; 2 * n];
        let a = warm.compute(&s, &tau0).unwrap().clone();
        cold.reset();
        let b = cold.compute(&s, &tau0).unwrap();
        assert!(max_diff(a.as_slice(), b.as_slice()) <= 1e-8 * (1.0 + max_abs(b.as_slice())));
        it_cold += cold.iterations().iter().sum::<usize>();
        count += n;
    }
    (warm.mean_iterations(), it_cold as f64 / count as f64)
}

#[test]
fn warm_start_mean_iterations_at_most_three() {
    let model = samples::single_link().unwrap();
    let t: SharedTransmission = Arc::new(cubic41());
    let (w, c) = warm_start_run(&model, &single_link_joints(t.clone()), &[t], 0.3, 0.3);
    println!("single link: mean Newton iterations warm {w:.2}, cold {c:.2}");
    assert!(w <= 3.0 && w < c);
    let (model, ts, b, dth, dq) = panda_set_up();
    let joints = VsaJoints::new(ts.clone(), &b, &dq, &dth).unwrap();
    let (w, c) = warm_start_run(&model, &joints, &ts, 0.1, 0.8);
    println!("Panda: mean Newton iterations warm {w:.2}, cold {c:.2}");
    assert!(w <= 3.0 && w < c);
}

struct Run {
    /// max |q − q₀| while the law worked
    link_error: f64,
    /// max |σ_t − σ_t0|
    stiffness_error: f64,
    /// max |q₀|
    reach: f64,
    /// max |σ_t0(t) − σ_t0(0)|
    sweep: f64,
    /// max |q| over the steps with |q − q₀| < 1e-6
    matched_reach: f64,
    /// the controller's error and its time, if any
    failure: Option<(f64, CtrlError)>,
    mean_iterations: f64,
    max_torque: f64,
}

/// Closed loop of scenario `vsa-cubic-cancel` (Sect. 5.1): two cubic transmissions (data of
/// 4.1), pre-charge θ₁(0) = +p, θ₂(0) = −p at rest, τ₁₀ = τ_p + a + b, τ₂₀ = −τ_p + a − b,
/// τ_p = τ_e(p), a = ±1 on [0, 2.5) / [2.5, 5), b = ±1 on [5, 7.5) / [7.5, 10). RK4 at
/// dt = 1e-4 with the law evaluated at every stage; the twin is integrated independently.
fn run_vsa_scenario(p: f64, duration: f64) -> Run {
    let model = samples::single_link().unwrap();
    let c = cubic41();
    let t: SharedTransmission = Arc::new(c);
    let mut ctrl = VsaCancellation::new(&model, &single_link_joints(t)).unwrap();
    let tau_p = c.torque(p).unwrap();
    let input = |time: f64| {
        let a = if time < 2.5 {
            1.0
        } else if time < 5.0 {
            -1.0
        } else {
            0.0
        };
        let b = if (5.0..7.5).contains(&time) {
            1.0
        } else if (7.5..10.0).contains(&time) {
            -1.0
        } else {
            0.0
        };
        [tau_p + a + b, -tau_p + a - b]
    };
    // x = [q, θ₁, θ₂, q̇, θ̇₁, θ̇₂]
    let rhs = |x: &[f64; 6], tau: [f64; 2], gravity: bool| -> [f64; 6] {
        let e1 = c.torque(x[0] - x[1]).unwrap();
        let e2 = c.torque(x[0] - x[2]).unwrap();
        let g = if gravity { MDG0 * x[0].sin() } else { 0.0 };
        [
            x[3],
            x[4],
            x[5],
            -(DQ * x[3] + g + e1 + e2) / M_LINK,
            (tau[0] + e1 - DTH * x[4]) / B,
            (tau[1] + e2 - DTH * x[5]) / B,
        ]
    };
    let mut failure = None;
    let mut max_torque: f64 = 0.0;
    let mut f_loaded = |x: &[f64; 6], time: f64| -> Option<[f64; 6]> {
        let s = AntagonisticState {
            q: &x[..1],
            theta: &x[1..3],
            dq: &x[3..4],
            dtheta: &x[4..6],
        };
        match ctrl.compute(&s, &input(time)) {
            Ok(tau) => {
                assert!(tau.iter().all(|v| v.is_finite()));
                max_torque = max_torque.max(tau.amax());
                Some(rhs(x, [tau[0], tau[1]], true))
            }
            Err(e) => {
                failure.get_or_insert((time, e));
                None
            }
        }
    };
    let mut f_free = |x: &[f64; 6], time: f64| Some(rhs(x, input(time), false));
    fn rk4(
        f: &mut dyn FnMut(&[f64; 6], f64) -> Option<[f64; 6]>,
        x: [f64; 6],
        t: f64,
        h: f64,
    ) -> Option<[f64; 6]> {
        let add = |a: [f64; 6], b: [f64; 6], s: f64| std::array::from_fn(|i| a[i] + s * b[i]);
        let k1 = f(&x, t)?;
        let k2 = f(&add(x, k1, h / 2.0), t + h / 2.0)?;
        let k3 = f(&add(x, k2, h / 2.0), t + h / 2.0)?;
        let k4 = f(&add(x, k3, h), t + h)?;
        Some(std::array::from_fn(|i| {
            x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        }))
    }
    let x_start = [0.0, p, -p, 0.0, 0.0, 0.0];
    let (mut x, mut x0) = (x_start, x_start);
    let dt = 1e-4;
    let sigma_t =
        |x: &[f64; 6]| c.stiffness(x[0] - x[1]).unwrap() + c.stiffness(x[0] - x[2]).unwrap();
    let s_start = sigma_t(&x0);
    let mut run = Run {
        link_error: 0.0,
        stiffness_error: 0.0,
        reach: 0.0,
        sweep: 0.0,
        matched_reach: 0.0,
        failure: None,
        mean_iterations: 0.0,
        max_torque: 0.0,
    };
    let steps = (duration / dt).round() as usize;
    for k in 0..steps {
        let time = k as f64 * dt;
        let Some(next) = rk4(&mut f_loaded, x, time, dt) else {
            break;
        };
        x = next;
        x0 = rk4(&mut f_free, x0, time, dt).unwrap();
        let e = (x[0] - x0[0]).abs();
        run.link_error = run.link_error.max(e);
        run.stiffness_error = run.stiffness_error.max((sigma_t(&x) - sigma_t(&x0)).abs());
        run.reach = run.reach.max(x0[0].abs());
        run.sweep = run.sweep.max((sigma_t(&x0) - s_start).abs());
        if e < 1e-6 {
            run.matched_reach = run.matched_reach.max(x[0].abs());
        }
    }
    run.mean_iterations = ctrl.mean_iterations();
    run.failure = failure;
    run.max_torque = max_torque;
    run
}

/// Scenario `vsa-cubic-cancel` with pre-charge ±0.3 rad (feasible for the whole run, see
/// the next test): q ≡ q₀ and σ_t ≡ σ_t0 over T = 10 s.
#[test]
fn closed_loop_vsa_cubic_cancel_follows_twin() {
    let r = run_vsa_scenario(0.3, 10.0);
    println!(
        "vsa-cubic-cancel (pre-charge 0.3), 10 s: max |q0| = {:.3}, max |q − q0| = {:.2e}; \
         σ_t varies by {:.3}, max |σ_t − σ_t0| = {:.2e}; mean Newton iterations {:.2}",
        r.reach, r.link_error, r.sweep, r.stiffness_error, r.mean_iterations
    );
    assert!(r.failure.is_none(), "{:?}", r.failure);
    assert!(r.reach > 0.05 && r.sweep > 0.01);
    assert!(r.link_error < 1e-6, "link error {}", r.link_error);
    assert!(
        r.stiffness_error < 1e-6,
        "stiffness error {}",
        r.stiffness_error
    );
    assert!(r.mean_iterations <= 3.0);
}

/// With the pre-charge ±0.1 rad of DESIGN §5 the scenario is infeasible: σ_t ≡ σ_t0 ≈ 230
/// N·mm/rad can hold at most 2τ_e(0.1) = 21 N·mm (fold φ₁ = φ₂ of the level set), i.e. the
/// link can follow its twin only while 245.25 sin|q| < 21, |q| < 0.0857 rad, which the twin
/// passes at t ≈ 3.3 s. The law follows the twin up to there and then reports an error;
/// it never returns NaN/inf.
#[test]
fn closed_loop_vsa_cubic_cancel_precharge_01_reaches_the_fold() {
    let r = run_vsa_scenario(0.1, 5.0);
    let q_fold = (2.0 * cubic41().torque(0.1).unwrap() / MDG0).asin();
    println!(
        "vsa-cubic-cancel (pre-charge 0.1): matched up to |q| = {:.4} (fold at {q_fold:.4}), \
         failure {:?}, largest torque {:.3e}",
        r.matched_reach, r.failure, r.max_torque
    );
    assert!(r.failure.is_some(), "the fold must be reported");
    let (t_fail, _) = r.failure.unwrap();
    assert!(t_fail > 2.5 && t_fail < 5.0);
    // (the twin's own σ_t0 and a₁ drift a little, so the fold is only approximately at q_fold)
    assert!(r.matched_reach > 0.95 * q_fold && r.matched_reach < 1.05 * q_fold);
}

#[test]
fn bad_inputs_and_parameters() {
    let model = samples::single_link().unwrap();
    let t: SharedTransmission = Arc::new(cubic41());
    let mut ctrl = VsaCancellation::new(&model, &single_link_joints(t.clone())).unwrap();
    let good = AntagonisticState {
        q: &[0.1],
        theta: &[0.0, 0.2],
        dq: &[0.0],
        dtheta: &[0.0, 0.0],
    };
    assert!(matches!(
        ctrl.compute(&good, &[0.0]),
        Err(CtrlError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        ctrl.compute(&good, &[0.0, f64::NAN]),
        Err(CtrlError::NonFinite { .. })
    ));
    let short = AntagonisticState {
        theta: &[0.0],
        ..good
    };
    assert!(matches!(
        ctrl.compute(&short, &[0.0, 0.0]),
        Err(CtrlError::DimensionMismatch { .. })
    ));
    let inf = AntagonisticState {
        dtheta: &[0.0, f64::INFINITY],
        ..good
    };
    assert!(matches!(
        ctrl.compute(&inf, &[0.0, 0.0]),
        Err(CtrlError::NonFinite { .. })
    ));
    // No solution of (40): |a₁| far too large for σ_t (huge link acceleration).
    let wild = AntagonisticState {
        q: &[0.0],
        theta: &[-1.0, 1.2],
        dq: &[0.0],
        dtheta: &[0.0, 0.0],
    };
    let r = VsaCancellation::new(&model, &single_link_joints(t.clone()))
        .unwrap()
        .compute(&wild, &[0.0, 0.0])
        .cloned();
    assert!(r.is_err() || r.unwrap().iter().all(|x| x.is_finite()));
    assert!(matches!(
        VsaJoints::new(vec![t.clone()], &[B], &[DQ], &[DTH, DTH]),
        Err(CtrlError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        VsaJoints::new(vec![t.clone()], &[B, -1.0], &[DQ], &[DTH, DTH]),
        Err(CtrlError::InvalidParameter { .. })
    ));
    let two = VsaJoints::uniform(2, cubic41(), B, DQ, DTH).unwrap();
    assert!(matches!(
        VsaCancellation::new(&model, &two),
        Err(CtrlError::DimensionMismatch { .. })
    ));
    let opts = flex_ctrl::NewtonOptions {
        max_iterations: 0,
        ..Default::default()
    };
    assert!(matches!(
        VsaCancellation::with_options(&model, &single_link_joints(t), opts),
        Err(CtrlError::InvalidParameter { .. })
    ));
}
