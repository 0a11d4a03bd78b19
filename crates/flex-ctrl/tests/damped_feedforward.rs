//! `DampedFeedforward` (001 slides, "Presence of dissipative terms"): the integrator of the
//! internal dynamics D θ̇_d + K θ_d = y_d(t) against closed-form solutions (polynomial and
//! sinusoidal forcing, both regimes of the step, forward and backward, repeated calls), the
//! D = 0 equivalence with `Feedforward`, reset and initial values, bad inputs, and the laws
//! built on it (`LinearTracking`, `TorqueTracking`).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::{
    Command, CtrlError, DampedFeedforward, ElasticDrives, ElasticLaw, ElasticState, Feedforward,
    LinearTracking, PdGains, Reference, ReferenceSample, Sines, TorqueTracking, Trajectory,
};
use flex_dyn::samples::{self, SampleRng};
use flex_dyn::{Data, Inertia, JointKind, Model, ModelBuilder, Se3, rnea_derivatives};
use nalgebra::{Matrix3, Vector3};

/// One prismatic joint along x with mass `m` and gravity across it: τ_rnea = m q̈ exactly, so
/// y_d = m q̈_d + (D + F_q)q̇_d + K q_d is linear in the reference.
fn slider(m: f64) -> Model {
    let mut b = ModelBuilder::new("slider");
    b.add_joint(
        0,
        "slide",
        JointKind::prismatic([1.0, 0.0, 0.0]).unwrap(),
        Se3::IDENTITY,
        Inertia::new(m, Vector3::zeros(), Matrix3::identity() * 0.01),
    )
    .unwrap();
    b.gravity([0.0, 0.0, -9.81]).unwrap();
    b.build().unwrap()
}

/// The slider's parameters.
#[derive(Debug, Clone, Copy)]
struct Slider {
    m: f64,
    b: f64,
    k: f64,
    d: f64,
    fq: f64,
    fth: f64,
}

impl Slider {
    fn model(&self) -> Model {
        slider(self.m)
    }

    fn drives(&self) -> ElasticDrives {
        ElasticDrives::new(&[self.b], &[self.k], &[self.fq], &[self.fth])
            .unwrap()
            .with_spring_damping(&[self.d])
            .unwrap()
    }

    /// a = K/D.
    fn a(&self) -> f64 {
        self.k / self.d
    }
}

/// The j-th derivative of Σ cᵢ tⁱ at t.
fn poly(c: &[f64], j: usize, t: f64) -> f64 {
    let mut s = 0.0;
    for (i, ci) in c.iter().enumerate().skip(j) {
        let f: f64 = (i - j + 1..=i).map(|x| x as f64).product();
        s += ci * f * t.powi((i - j) as i32);
    }
    s
}

/// A cubic reference q_d = Σ cᵢ tⁱ (i ≤ 3) and the exact solution of the slider's internal
/// dynamics from θ(t0) = th0: θ = θ_p + e^{−a(t − t0)}(th0 − θ_p(t0)), θ_p the polynomial
/// particular solution.
struct CubicCase {
    p: Slider,
    c: [f64; 4],
    /// Coefficients of y_d(t) (a cubic).
    y: [f64; 4],
    t0: f64,
    th0: f64,
}

impl CubicCase {
    fn new(p: Slider, c: [f64; 4], t0: f64, off_manifold: f64) -> Self {
        let at = |i: usize| c.get(i).copied().unwrap_or(0.0);
        let y: [f64; 4] = core::array::from_fn(|i| {
            p.k * at(i)
                + (p.d + p.fq) * (i + 1) as f64 * at(i + 1)
                + p.m * ((i + 2) * (i + 1)) as f64 * at(i + 2)
        });
        let mut case = Self {
            p,
            c,
            y,
            t0,
            th0: 0.0,
        };
        case.th0 = case.particular(t0).0 + off_manifold;
        case
    }

    fn reference(&self, t: f64) -> [[f64; 1]; 5] {
        core::array::from_fn(|j| [poly(&self.c, j, t)])
    }

    /// (θ_p, θ̇_p) at t.
    fn particular(&self, t: f64) -> (f64, f64) {
        let tau = self.p.d / self.p.k;
        let y = |j| poly(&self.y, j, t);
        (
            (y(0) - tau * y(1) + tau * tau * y(2) - tau.powi(3) * y(3)) / self.p.k,
            (y(1) - tau * y(2) + tau * tau * y(3)) / self.p.k,
        )
    }

    /// The exact (θ, θ̇) at t.
    fn exact(&self, t: f64) -> (f64, f64) {
        let (p0, _) = self.particular(self.t0);
        let (p, dp) = self.particular(t);
        let e = (-self.p.a() * (t - self.t0)).exp();
        (
            p + e * (self.th0 - p0),
            dp - self.p.a() * e * (self.th0 - p0),
        )
    }
}

fn view(s: &[[f64; 1]; 5]) -> Reference<'_> {
    Reference {
        q: &s[0],
        dq: &s[1],
        ddq: &s[2],
        d3q: &s[3],
        d4q: &s[4],
    }
}

/// Runs `ff` through the times `t0 + Σ steps` and returns the largest errors of θ_d
/// (relative to max(|θ|, 1)) and θ̇_d (relative to max(|θ̇|, a·|θ|, 1)) against the exact
/// solution.
fn cubic_errors(case: &CubicCase, steps: &[f64]) -> (f64, f64) {
    let mut ff = DampedFeedforward::new(&case.p.model(), &case.p.drives()).unwrap();
    ff.set_initial_motor_position(&[case.th0]).unwrap();
    let mut t = case.t0;
    let (mut e_th, mut e_w) = (0.0f64, 0.0f64);
    for h in core::iter::once(&0.0).chain(steps) {
        t += h;
        let s = case.reference(t);
        let o = ff.compute(t, &view(&s)).unwrap();
        let (got_th, got_w) = (o.theta[0], o.dtheta[0]);
        let (th, w) = case.exact(t);
        let err = (got_th - th).abs() / th.abs().max(1.0);
        if std::env::var("DEBUG_STEPS").is_ok() {
            println!(
                "t={t} h={h} a·h={} th={got_th:e} exact={th:e} rel={err:e}",
                case.p.a() * h
            );
        }
        e_th = e_th.max(err);
        e_w = e_w.max((got_w - w).abs() / w.abs().max(case.p.a() * th.abs()).max(1.0));
        assert_eq!(ff.anchor_time(), Some(t));
    }
    (e_th, e_w)
}

#[test]
fn cubic_forcing_is_integrated_exactly_in_both_regimes_and_directions() {
    // Stiff: a = 1000 (K = 5000, D = 5). Steps with a·h from 0 (repeated calls) through the
    // Taylor regime (a·|h| < 1), the switch at a·|h| = 1 and the polynomial regime, backward
    // jumps included.
    let stiff = Slider {
        m: 1.3,
        b: 0.5,
        k: 5000.0,
        d: 5.0,
        fq: 0.3,
        fth: 0.2,
    };
    let c = [0.2, -0.7, 1.1, 0.9];
    let steps = [
        1e-5, 1e-5, 0.0, 0.0, 5e-4, 9.99e-4, 1e-3, 1.001e-3, 3e-3, -2e-4, -1.5e-3, 0.0, 0.05,
        -1e-3, 2e-6, 0.3, 1e-4,
    ];
    for off in [0.0, 0.01] {
        let case = CubicCase::new(stiff, c, 0.2, off);
        let (e_th, e_w) = cubic_errors(&case, &steps);
        println!("stiff, off-manifold {off}: theta {e_th:.2e}, dtheta {e_w:.2e}");
        assert!(e_th < 1e-15, "{e_th:e}");
        assert!(e_w < 1e-15, "{e_w:e}");
    }
    // Slow: a = 0.5 (K = 2, D = 4); a·h = 1 at h = 2 s.
    let slow = Slider {
        m: 0.7,
        b: 0.3,
        k: 2.0,
        d: 4.0,
        fq: 0.1,
        fth: 0.0,
    };
    let steps = [
        0.01, 0.0, 0.5, 1.9, 1.999, 2.0, 2.001, -0.3, -2.5, 6.0, 1e-9, -1e-7, 0.25,
    ];
    for off in [0.0, 0.3] {
        let case = CubicCase::new(slow, [0.1, 0.3, -0.05, 0.01], -1.0, off);
        let (e_th, e_w) = cubic_errors(&case, &steps);
        println!("slow, off-manifold {off}: theta {e_th:.2e}, dtheta {e_w:.2e}");
        assert!(e_th < 1e-15, "{e_th:e}");
        assert!(e_w < 1e-15, "{e_w:e}");
    }
}

/// θ_d of the slider under q_d = off + A sin(ωt + φ), stepped with `h` from `t0` over
/// `steps` steps, against the exact solution; returns the largest error of θ_d relative to
/// max|θ_d|.
fn sine_error(p: Slider, omega: f64, t0: f64, h: f64, steps: usize, off_manifold: f64) -> f64 {
    let (off, amp, phase) = (0.3, 0.5, 0.4);
    let traj = Sines::single(&[off], &[amp], &[omega], &[phase]).unwrap();
    let mut sample = ReferenceSample::new(1);
    // Dθ' + Kθ = K·off + α sin(ωt + φ) + β cos(ωt + φ).
    let alpha = amp * (p.k - p.m * omega * omega);
    let beta = amp * (p.d + p.fq) * omega;
    let det = p.k * p.k + p.d * p.d * omega * omega;
    let (pp, qq) = (
        (p.k * alpha + p.d * omega * beta) / det,
        (p.k * beta - p.d * omega * alpha) / det,
    );
    let particular = |t: f64| {
        let arg = omega * t + phase;
        off + pp * arg.sin() + qq * arg.cos()
    };
    let th0 = particular(t0) + off_manifold;
    let exact = |t: f64| particular(t) + (-p.a() * (t - t0)).exp() * (th0 - particular(t0));
    let mut ff = DampedFeedforward::new(&p.model(), &p.drives()).unwrap();
    ff.set_initial_motor_position(&[th0]).unwrap();
    let mut err = 0.0f64;
    for i in 0..=steps {
        let t = t0 + i as f64 * h;
        traj.sample_into(t, &mut sample).unwrap();
        let th = ff.compute(t, &sample.view()).unwrap().theta[0];
        err = err.max((th - exact(t)).abs());
    }
    err / (off.abs() + pp.hypot(qq) + off_manifold.abs())
}

#[test]
fn sinusoidal_forcing_matches_the_closed_form() {
    // Stiff, Taylor regime (a·h = 0.1) and polynomial regime (a·h = 2).
    let stiff = Slider {
        m: 1.3,
        b: 0.5,
        k: 5000.0,
        d: 5.0,
        fq: 0.3,
        fth: 0.2,
    };
    for (h, steps) in [(1e-4, 20_000), (2e-3, 1000)] {
        for off in [0.0, 0.02] {
            let e = sine_error(stiff, 0.5, 0.1, h, steps, off);
            println!("stiff a·h = {}: {e:.2e}", stiff.a() * h);
            assert!(e < 1e-15, "h = {h}: {e:e}");
        }
    }
    let stiffer = Slider { k: 5e4, ..stiff };
    let e = sine_error(stiffer, 3.0, 0.0, 2e-4, 10_000, 0.01);
    println!("stiffer a·h = {}: {e:.2e}", stiffer.a() * 2e-4);
    assert!(e < 1e-15, "{e:e}");
    // Slow (a = 0.5), Taylor regime; backward too (negative h).
    let slow = Slider {
        m: 0.7,
        b: 0.3,
        k: 2.0,
        d: 4.0,
        fq: 0.1,
        fth: 0.0,
    };
    for h in [1e-3, -1e-3] {
        let e = sine_error(slow, 1.0, 0.5, h, 3000, 0.2);
        println!("slow a·h = {}: {e:.2e}", slow.a() * h);
        assert!(e < 5e-15, "h = {h}: {e:e}");
    }
}

/// max |a − b| ≤ tol·max(1, max|b|).
fn close(a: &nalgebra::DVector<f64>, b: &nalgebra::DVector<f64>, tol: f64) {
    let scale = b.amax().max(1.0);
    let err = (a - b).amax();
    assert!(err <= tol * scale, "{err:e} > {tol:e}·{scale:e}\n{a}\n{b}");
}

fn random_reference(rng: &mut SampleRng, n: usize) -> [Vec<f64>; 5] {
    [
        rng.vec(n, -1.5, 1.5),
        rng.vec(n, -1.0, 1.0),
        rng.vec(n, -2.0, 2.0),
        rng.vec(n, -5.0, 5.0),
        rng.vec(n, -10.0, 10.0),
    ]
}

fn rview(s: &[Vec<f64>; 5]) -> Reference<'_> {
    Reference {
        q: &s[0],
        dq: &s[1],
        ddq: &s[2],
        d3q: &s[3],
        d4q: &s[4],
    }
}

fn panda_drives(rng: &mut SampleRng, n: usize, d: &[f64]) -> ElasticDrives {
    ElasticDrives::new(
        &rng.vec(n, 0.2, 1.0),
        &rng.vec(n, 1000.0, 6000.0),
        &rng.vec(n, 0.0, 0.5),
        &rng.vec(n, 0.0, 0.5),
    )
    .unwrap()
    .with_spring_damping(d)
    .unwrap()
}

#[test]
fn without_spring_damping_it_is_the_algebraic_feedforward_bit_for_bit() {
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    let mut rng = SampleRng::new(11);
    let drives = panda_drives(&mut rng, n, &vec![0.0; n]);
    let mut ff = Feedforward::new(&model, &drives).unwrap();
    let mut dff = DampedFeedforward::new(&model, &drives).unwrap();
    assert!(!dff.is_dynamic());
    let mut data = Data::new(&model);
    for i in 0..20 {
        let s = random_reference(&mut rng, n);
        let r = rview(&s);
        let a = ff.compute(&r).unwrap();
        // Any time, any order: the time plays no role.
        let b = dff
            .compute(if i % 2 == 0 { 0.1 * i as f64 } else { -3.0 }, &r)
            .unwrap();
        assert_eq!(a.tau, b.tau);
        assert_eq!(a.theta, b.theta);
        assert_eq!(a.dtheta, b.dtheta);
        let d = rnea_derivatives(&model, &mut data, r.q, r.dq, r.ddq, r.d3q, r.d4q).unwrap();
        for j in 0..n {
            let (k, fq) = (drives.stiffness()[j], drives.link_damping()[j]);
            assert_eq!(b.tau_j[j], k * (b.theta[j] - r.q[j]));
            assert_eq!(b.dtau_j[j], k * (b.dtheta[j] - r.dq[j]));
            let ddth = r.ddq[j] + (d.ddtau[j] + fq * r.d3q[j]) / k;
            assert_eq!(b.ddtheta[j], ddth);
        }
    }
    // The same with linear tracking: compute, compute_at and the trait give the same torque.
    let gains = PdGains::uniform(n, 80.0, 6.0).unwrap();
    let mut lt = LinearTracking::new(&model, &drives, &gains).unwrap();
    let s = random_reference(&mut rng, n);
    let x = random_reference(&mut rng, n);
    let st = ElasticState {
        q: &x[0],
        theta: &x[1],
        dq: &x[2],
        dtheta: &x[3],
    };
    let a = lt.compute(&st, &rview(&s)).unwrap().clone();
    let b = lt.compute_at(7.5, &st, &rview(&s)).unwrap().clone();
    let mut c = vec![0.0; n];
    lt.compute_into(&st, &Command::at(-1.0).with_reference(rview(&s)), &mut c)
        .unwrap();
    assert_eq!(a, b);
    assert_eq!(a.as_slice(), &c[..]);
    let o = ff.compute(&rview(&s)).unwrap();
    for j in 0..n {
        let expect = o.tau[j]
            + gains.kp()[j] * (o.theta[j] - st.theta[j])
            + gains.kd()[j] * (o.dtheta[j] - st.dtheta[j]);
        assert_eq!(a[j], expect);
    }
}

#[test]
fn undamped_joints_of_a_mixed_robot_are_algebraic_bit_for_bit() {
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    let mut rng = SampleRng::new(12);
    let d: Vec<f64> = (0..n).map(|j| if j % 2 == 0 { 0.0 } else { 5.0 }).collect();
    let drives = panda_drives(&mut rng, n, &d);
    let undamped = panda_drives(&mut SampleRng::new(12), n, &vec![0.0; n]);
    assert_eq!(drives.stiffness(), undamped.stiffness());
    let mut ff = Feedforward::new(&model, &undamped).unwrap();
    let mut dff = DampedFeedforward::new(&model, &drives).unwrap();
    assert!(dff.is_dynamic());
    for i in 0..5 {
        let s = random_reference(&mut rng, n);
        let a = ff.compute(&rview(&s)).unwrap();
        let b = dff.compute(1e-3 * i as f64, &rview(&s)).unwrap();
        for j in (0..n).step_by(2) {
            assert_eq!(a.tau[j], b.tau[j]);
            assert_eq!(a.theta[j], b.theta[j]);
            assert_eq!(a.dtheta[j], b.dtheta[j]);
        }
    }
}

#[test]
fn outputs_satisfy_the_damped_link_and_motor_equations() {
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    let mut rng = SampleRng::new(13);
    let d = rng.vec(n, 1.0, 8.0);
    let drives = panda_drives(&mut rng, n, &d);
    let mut dff = DampedFeedforward::new(&model, &drives).unwrap();
    let mut data = Data::new(&model);
    let s = random_reference(&mut rng, n);
    let r = rview(&s);
    // An arbitrary (off-manifold) start, then a step: the equations hold at every call.
    dff.set_initial_motor_position(&rng.vec(n, -1.0, 1.0))
        .unwrap();
    for t in [0.0, 0.0, 1e-3] {
        let o = dff.compute(t, &r).unwrap();
        let d = rnea_derivatives(&model, &mut data, r.q, r.dq, r.ddq, r.d3q, r.d4q).unwrap();
        for j in 0..n {
            let (b, k, fq, fth, ds) = (
                drives.motor_inertia()[j],
                drives.stiffness()[j],
                drives.link_damping()[j],
                drives.motor_damping()[j],
                drives.spring_damping()[j],
            );
            let spring = ds * (o.dtheta[j] - r.dq[j]) + k * (o.theta[j] - r.q[j]);
            let link = d.tau[j] + fq * r.dq[j];
            assert!(
                (spring - link).abs() < 1e-10 * link.abs().max(1.0),
                "link {j}"
            );
            let rate = ds * (o.ddtheta[j] - r.ddq[j]) + k * (o.dtheta[j] - r.dq[j]);
            let dlink = d.dtau[j] + fq * r.ddq[j];
            assert!(
                (rate - dlink).abs() < 1e-9 * dlink.abs().max(1.0),
                "rate {j}"
            );
            let motor = b * o.ddtheta[j] + fth * o.dtheta[j] + spring;
            assert!(
                (motor - o.tau[j]).abs() < 1e-9 * o.tau[j].abs().max(1.0),
                "motor {j}"
            );
        }
    }
}

#[test]
fn the_default_start_is_the_slow_manifold_and_at_rest_the_static_compensation() {
    let p = Slider {
        m: 1.3,
        b: 0.5,
        k: 5000.0,
        d: 5.0,
        fq: 0.3,
        fth: 0.2,
    };
    let case = CubicCase::new(p, [0.2, -0.7, 1.1, 0.9], 0.4, 0.0);
    let mut ff = DampedFeedforward::new(&p.model(), &p.drives()).unwrap();
    let s = case.reference(0.4);
    let y = poly(&case.y, 0, 0.4);
    let dy = poly(&case.y, 1, 0.4);
    let o = ff.compute(0.4, &view(&s)).unwrap();
    assert!((o.theta[0] - (y - p.d / p.k * dy) / p.k).abs() < 1e-16);
    // On the slow manifold to first order: within (D/K)² of the particular solution.
    assert!((o.theta[0] - case.particular(0.4).0).abs() < 1e-5);
    // At rest (q_d constant): θ_d = q_d + K⁻¹g(q_d), θ̇_d = 0, τ_d = g(q_d).
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    let drives = ElasticDrives::uniform(n, 0.5, 5000.0, 0.1, 0.2)
        .unwrap()
        .with_spring_damping(&vec![5.0; n])
        .unwrap();
    let mut ff = DampedFeedforward::new(&model, &drives).unwrap();
    let q = SampleRng::new(3).vec(n, -1.0, 1.0);
    let z = vec![0.0; n];
    let r = Reference {
        q: &q,
        dq: &z,
        ddq: &z,
        d3q: &z,
        d4q: &z,
    };
    let g = flex_dyn::gravity(&model, &mut Data::new(&model), &q)
        .unwrap()
        .clone();
    let (th0, w0) = ff.initial_motor_state(0.0, &r).unwrap();
    let (th0, w0) = (th0.clone(), w0.clone());
    for t in [0.0, 0.5, 2.0] {
        let o = ff.compute(t, &r).unwrap();
        for j in 0..n {
            assert!((o.theta[j] - (q[j] + g[j] / 5000.0)).abs() < 1e-15, "{j}");
            assert!(o.dtheta[j].abs() < 1e-10);
            assert!((o.tau[j] - g[j]).abs() < 1e-9 * g[j].abs().max(1.0));
            assert!((o.tau_j[j] - g[j]).abs() < 1e-9 * g[j].abs().max(1.0));
        }
        if t == 0.0 {
            assert_eq!(o.theta, &th0);
            assert_eq!(o.dtheta, &w0);
        }
    }
}

#[test]
fn reset_initial_values_and_the_initial_state_helper() {
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    let mut rng = SampleRng::new(14);
    let drives = panda_drives(&mut rng, n, &vec![5.0; n]);
    let mut ff = DampedFeedforward::new(&model, &drives).unwrap();
    let traj = Sines::single(
        &rng.vec(n, -0.5, 0.5),
        &rng.vec(n, 0.1, 0.5),
        &rng.vec(n, 0.5, 2.0),
        &rng.vec(n, 0.0, 3.0),
    )
    .unwrap();
    let run = |ff: &mut DampedFeedforward, times: &[f64]| {
        let mut sample = ReferenceSample::new(n);
        let mut out = Vec::new();
        for &t in times {
            traj.sample_into(t, &mut sample).unwrap();
            let o = ff.compute(t, &sample.view()).unwrap();
            out.push((o.tau.clone(), o.theta.clone(), o.dtheta.clone()));
        }
        out
    };
    let times = [0.2, 0.2005, 0.201, 0.25];
    let mut sample = ReferenceSample::new(n);
    // The helper predicts the first call and changes nothing.
    traj.sample_into(0.2, &mut sample).unwrap();
    let (th0, w0) = ff.initial_motor_state(0.2, &sample.view()).unwrap();
    let (th0, w0) = (th0.clone(), w0.clone());
    assert_eq!(ff.anchor_time(), None);
    let first = run(&mut ff, &times);
    assert_eq!(first[0].1, th0);
    assert_eq!(first[0].2, w0);
    // Anchored: the helper gives the state integrated from the anchor, without moving it.
    traj.sample_into(0.3, &mut sample).unwrap();
    let (th_peek, _) = ff.initial_motor_state(0.3, &sample.view()).unwrap();
    let th_peek = th_peek.clone();
    assert_eq!(ff.anchor_time(), Some(0.25));
    let after = run(&mut ff, &[0.3]);
    assert_eq!(after[0].1, th_peek);
    // reset forgets: the same calls give the same results, bit for bit.
    ff.reset();
    assert_eq!(ff.anchor_time(), None);
    assert_eq!(run(&mut ff, &times), first);
    // A clone carries the anchor.
    let mut twin = ff.clone();
    assert_eq!(run(&mut ff, &[0.31]), run(&mut twin, &[0.31]));
    // A user-given start applies at the first call after reset (and after every reset).
    let theta0 = rng.vec(n, -1.0, 1.0);
    ff.set_initial_motor_position(&theta0).unwrap();
    assert_ne!(run(&mut ff, &[0.4])[0].1.as_slice(), &theta0[..]);
    for _ in 0..2 {
        ff.reset();
        let o = run(&mut ff, &[0.2, 0.21]);
        assert_eq!(o[0].1.as_slice(), &theta0[..]);
    }
    ff.clear_initial_motor_position();
    ff.reset();
    assert_eq!(run(&mut ff, &times), first);
}

#[test]
fn bad_inputs_are_errors_and_leave_the_anchor() {
    let model = samples::planar_two_link();
    let drives = ElasticDrives::uniform(2, 0.5, 2000.0, 0.1, 0.1)
        .unwrap()
        .with_spring_damping(&[5.0, 3.0])
        .unwrap();
    let mut ff = DampedFeedforward::new(&model, &drives).unwrap();
    let ok = [
        vec![0.1, 0.2],
        vec![0.3, -0.1],
        vec![0.0, 0.5],
        vec![1.0, 0.0],
        vec![0.0; 2],
    ];
    ff.compute(0.0, &rview(&ok)).unwrap();
    let mut twin = ff.clone();
    for t in [f64::NAN, f64::INFINITY] {
        assert!(matches!(
            ff.compute(t, &rview(&ok)),
            Err(CtrlError::NonFinite { what: "time t" })
        ));
        assert!(ff.initial_motor_state(t, &rview(&ok)).is_err());
    }
    for row in 0..5 {
        let mut bad = ok.clone();
        bad[row][1] = f64::NAN;
        assert!(matches!(
            ff.compute(1e-3, &rview(&bad)),
            Err(CtrlError::NonFinite { .. })
        ));
        let mut short = ok.clone();
        short[row].pop();
        assert!(matches!(
            ff.compute(1e-3, &rview(&short)),
            Err(CtrlError::DimensionMismatch { .. })
        ));
    }
    // A backward jump amplifies the off-manifold part by e^{a|h|} (a = 400 and 667 here):
    // beyond 36 time constants it is an error, not an output; shorter ones are fine.
    ff.set_initial_motor_position(&[2.0, -2.0]).unwrap();
    let mut far = ff.clone();
    far.reset();
    far.compute(0.0, &rview(&ok)).unwrap();
    let e = far.compute(-0.1, &rview(&ok)).unwrap_err();
    assert!(matches!(e, CtrlError::InvalidParameter { .. }), "{e}");
    assert!(e.to_string().contains("reset()"), "{e}");
    assert_eq!(far.anchor_time(), Some(0.0));
    assert!(far.compute(-0.05, &rview(&ok)).is_ok());
    // None of the failed calls moved the anchor.
    assert_eq!(ff.anchor_time(), Some(0.0));
    let a = ff.compute(1e-3, &rview(&ok)).unwrap().theta.clone();
    let b = twin.compute(1e-3, &rview(&ok)).unwrap().theta.clone();
    assert_eq!(a, b);
    for bad in [&[1.0][..], &[f64::NAN, 0.0][..]] {
        assert!(ff.set_initial_motor_position(bad).is_err());
    }
    // Drives that do not fit the model.
    let three = ElasticDrives::uniform(3, 0.5, 2000.0, 0.0, 0.0).unwrap();
    assert!(matches!(
        DampedFeedforward::new(&model, &three),
        Err(CtrlError::DimensionMismatch { .. })
    ));
}

#[test]
fn linear_tracking_with_spring_damping_needs_the_time() {
    let model = samples::planar_two_link();
    let drives = ElasticDrives::uniform(2, 0.5, 2000.0, 0.1, 0.1)
        .unwrap()
        .with_spring_damping(&[5.0, 0.0])
        .unwrap();
    let gains = PdGains::uniform(2, 100.0, 10.0).unwrap();
    let mut lt = LinearTracking::new(&model, &drives, &gains).unwrap();
    let r = [
        vec![0.1, 0.2],
        vec![0.3, -0.1],
        vec![0.0, 0.5],
        vec![1.0, 0.0],
        vec![0.0; 2],
    ];
    let x = [vec![0.1, 0.25], vec![0.2, 0.0]];
    let st = ElasticState {
        q: &x[0],
        theta: &x[0],
        dq: &x[1],
        dtheta: &x[1],
    };
    let e = lt.compute(&st, &rview(&r)).unwrap_err();
    assert!(matches!(e, CtrlError::MissingCommand { .. }), "{e}");
    assert!(e.to_string().contains("compute_at"), "{e}");
    // compute_at and the trait path (with the command's t) agree; reset through the trait.
    let a = lt.compute_at(0.0, &st, &rview(&r)).unwrap().clone();
    let b = lt.compute_at(1e-3, &st, &rview(&r)).unwrap().clone();
    assert_ne!(a, b);
    let mut via = [0.0; 2];
    ElasticLaw::reset(&mut lt);
    assert_eq!(lt.feedforward().anchor_time(), None);
    for (t, expect) in [(0.0, &a), (1e-3, &b)] {
        lt.compute_into(&st, &Command::at(t).with_reference(rview(&r)), &mut via)
            .unwrap();
        assert_eq!(&via[..], expect.as_slice());
    }
}

#[test]
fn torque_tracking_on_the_nominal_state_is_the_feedforward() {
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    let mut rng = SampleRng::new(15);
    let drives = panda_drives(&mut rng, n, &vec![5.0; n]);
    let motor = PdGains::uniform(n, 200.0, 20.0).unwrap();
    let torque = PdGains::uniform(n, 2.0, 0.01).unwrap();
    let mut tt = TorqueTracking::new(&model, &drives, &motor, &torque).unwrap();
    let mut ff = DampedFeedforward::new(&model, &drives).unwrap();
    let s = random_reference(&mut rng, n);
    let r = rview(&s);
    for t in [0.0, 1e-3, 2e-3] {
        let o = ff.compute(t, &r).unwrap();
        let (th, w) = (o.theta.as_slice().to_vec(), o.dtheta.as_slice().to_vec());
        let tau_d = o.tau.clone();
        let st = ElasticState {
            q: r.q,
            theta: &th,
            dq: r.dq,
            dtheta: &w,
        };
        // Equal up to the rounding of θ_d = q_d + φ_d (τ_J,d = Kφ_d, τ_J = K(θ − q)).
        let tau = tt.compute(t, &st, &r).unwrap().clone();
        close(&tau, &tau_d, 1e-11);
        close(tt.joint_torque(), tt.desired_joint_torque(), 1e-12);
        close(
            tt.joint_torque_rate(),
            tt.desired_joint_torque_rate(),
            1e-12,
        );
    }
    // Off the nominal state: the formula of the slides, term by term.
    let x = random_reference(&mut rng, n);
    let st = ElasticState {
        q: &x[0],
        theta: &x[1],
        dq: &x[2],
        dtheta: &x[3],
    };
    let tau = tt.compute(3e-3, &st, &r).unwrap().clone();
    let o = ff.compute(3e-3, &r).unwrap();
    for j in 0..n {
        let k = drives.stiffness()[j];
        let (tj, dtj) = (k * (st.theta[j] - st.q[j]), k * (st.dtheta[j] - st.dq[j]));
        assert_eq!(tt.joint_torque()[j], tj);
        assert_eq!(tt.desired_joint_torque()[j], o.tau_j[j]);
        let expect = o.tau[j]
            + motor.kp()[j] * (o.theta[j] - st.theta[j])
            + motor.kd()[j] * (o.dtheta[j] - st.dtheta[j])
            + torque.kp()[j] * (o.tau_j[j] - tj)
            + torque.kd()[j] * (o.dtau_j[j] - dtj);
        assert!(
            (tau[j] - expect).abs() <= 1e-12 * expect.abs().max(1.0),
            "{j}"
        );
    }
    // The trait: kind, the command's time, a reference is required, reset.
    let mut via = vec![0.0; n];
    let mut twin = tt.clone();
    tt.compute_into(&st, &Command::at(4e-3).with_reference(r), &mut via)
        .unwrap();
    assert_eq!(&via[..], twin.compute(4e-3, &st, &r).unwrap().as_slice());
    assert_eq!(tt.kind(), "torque_tracking");
    assert_eq!(ElasticLaw::nv(&tt), n);
    assert!(matches!(
        tt.compute_into(&st, &Command::at(5e-3), &mut via),
        Err(CtrlError::MissingCommand {
            law: "torque_tracking",
            ..
        })
    ));
    ElasticLaw::reset(&mut tt);
    assert_eq!(tt.feedforward().anchor_time(), None);
    // Bad sizes.
    assert!(
        TorqueTracking::new(
            &model,
            &drives,
            &PdGains::uniform(2, 1.0, 1.0).unwrap(),
            &torque
        )
        .is_err()
    );
    assert!(
        TorqueTracking::new(
            &model,
            &drives,
            &motor,
            &PdGains::uniform(3, 1.0, 1.0).unwrap()
        )
        .is_err()
    );
    let short = ElasticState {
        q: &x[0][1..],
        ..st
    };
    assert!(matches!(
        tt.compute(0.0, &short, &r),
        Err(CtrlError::DimensionMismatch { .. })
    ));
    let mut nan = x[1].clone();
    nan[0] = f64::NAN;
    assert!(matches!(
        tt.compute(0.0, &ElasticState { theta: &nan, ..st }, &r),
        Err(CtrlError::NonFinite { .. })
    ));
}

/// Sampled use (one call per control period) against RK4-stage use (calls every 50 µs): the
/// same θ_d, θ̇_d, τ_d at the common instants, up to the forcing's interpolation error
/// (≤ h⁴·max|z_d⁽⁴⁾|/384).
#[test]
fn coarse_and_fine_call_grids_agree() {
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    let drives = ElasticDrives::uniform(n, 0.5, 5000.0, 0.2, 0.3)
        .unwrap()
        .with_spring_damping(&vec![5.0; n])
        .unwrap();
    let home = [0.0, -0.6, 0.0, -2.2, 0.0, 1.6, 0.8];
    let traj = Sines::single(
        &home,
        &[0.4, 0.3, 0.4, 0.3, 0.5, 0.4, 0.6],
        &[1.0, 1.5, 1.2, 2.0, 1.7, 2.2, 2.5],
        &[0.0; 7],
    )
    .unwrap();
    let mut coarse = DampedFeedforward::new(&model, &drives).unwrap();
    let mut fine = DampedFeedforward::new(&model, &drives).unwrap();
    let mut sample = ReferenceSample::new(n);
    let (mut e_th, mut e_w, mut e_tau) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..=1000 {
        let t = 1e-3 * f64::from(i);
        for j in (if i == 0 { 20 } else { 1 })..=20 {
            let tf = t - 1e-3 + 5e-5 * f64::from(j);
            traj.sample_into(tf, &mut sample).unwrap();
            fine.compute(tf, &sample.view()).unwrap();
        }
        traj.sample_into(t, &mut sample).unwrap();
        let c = coarse.compute(t, &sample.view()).unwrap();
        e_th = e_th.max((c.theta - fine.motor_position()).amax());
        e_w = e_w.max((c.dtheta - fine.motor_velocity()).amax());
        e_tau = e_tau.max((c.tau - fine.nominal_torque()).amax());
    }
    println!(
        "1 ms vs 50 µs calls over 1 s: theta {e_th:.2e} rad, dtheta {e_w:.2e} rad/s, tau {e_tau:.2e} N·m"
    );
    assert!(
        e_th < 1e-14 && e_w < 1e-11 && e_tau < 1e-8,
        "{e_th:e} {e_w:e} {e_tau:e}"
    );
}

/// The torque-sensor path of torque tracking equals the state path when the sensor reads
/// τ_J = K(θ − q), τ̇_J = K(θ̇ − q̇) with the law's K, and it reads nothing else: changing q
/// changes nothing once τ_J is given.
#[test]
fn torque_tracking_from_a_torque_sensor_equals_the_state_path() {
    use flex_ctrl::TorqueSensorState;
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    let mut rng = SampleRng::new(21);
    let drives = panda_drives(&mut rng, n, &vec![5.0; n]);
    let motor = PdGains::uniform(n, 200.0, 20.0).unwrap();
    let torque = PdGains::uniform(n, 2.0, 0.01).unwrap();
    let mut a = TorqueTracking::new(&model, &drives, &motor, &torque).unwrap();
    let mut b = a.clone();
    let s = random_reference(&mut rng, n);
    let r = rview(&s);
    let q: Vec<f64> = r.q.iter().map(|x| x + 0.01).collect();
    let th: Vec<f64> = r.q.iter().map(|x| x + 0.02).collect();
    let (dq, w) = (vec![0.1; n], vec![-0.2; n]);
    let k = drives.stiffness();
    let tau_j: Vec<f64> = (0..n).map(|j| k[j] * (th[j] - q[j])).collect();
    let dtau_j: Vec<f64> = (0..n).map(|j| k[j] * (w[j] - dq[j])).collect();
    for t in [0.0, 1e-3] {
        let st = ElasticState {
            q: &q,
            theta: &th,
            dq: &dq,
            dtheta: &w,
        };
        let from_state = a.compute(t, &st, &r).unwrap().clone();
        let m = TorqueSensorState {
            theta: &th,
            dtheta: &w,
            tau_j: &tau_j,
            dtau_j: &dtau_j,
        };
        let from_sensor = b.compute_with_torque(t, &m, &r).unwrap().clone();
        close(&from_state, &from_sensor, 1e-9);
        assert_eq!(b.joint_torque().as_slice(), tau_j.as_slice());
    }
    let bad = [f64::NAN; 7];
    let m = TorqueSensorState {
        theta: &th,
        dtheta: &w,
        tau_j: &bad,
        dtau_j: &dtau_j,
    };
    assert!(b.compute_with_torque(2e-3, &m, &r).is_err());
}
