//! The elastic-joint controllers against closed forms and independent evaluations built from
//! M, ∂g/∂q and finite differences of the model (seeded random states).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::{
    CancellingPd, CtrlError, ElasticDrives, ElasticState, FeedbackLinearization, Feedforward,
    FlGains, GravityCancellation, LinearTracking, MotorPd, PdConstantGravity, PdGains,
    PdOnlineGravity, PdQuasiStatic, Reference,
};
use flex_dyn::samples::{self, SampleRng, SingleLink};
use flex_dyn::{Data, Model, crba, gravity, nonlinear_effects};
use nalgebra::{DMatrix, DVector};

fn close(what: &str, a: &[f64], b: &[f64], tol: f64) {
    let scale = b.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    let err = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        err <= tol * scale,
        "{what}: {err:e} > {tol:e}·{scale:e}\n{a:?}\n{b:?}"
    );
}

struct St {
    q: Vec<f64>,
    th: Vec<f64>,
    dq: Vec<f64>,
    dth: Vec<f64>,
}

impl St {
    fn random(rng: &mut SampleRng, n: usize, defl: f64) -> Self {
        let q = rng.vec(n, -1.5, 1.5);
        let th = q.iter().map(|x| x + rng.range(-defl, defl)).collect();
        Self {
            q,
            th,
            dq: rng.vec(n, -1.0, 1.0),
            dth: rng.vec(n, -1.0, 1.0),
        }
    }
    fn view(&self) -> ElasticState<'_> {
        ElasticState {
            q: &self.q,
            theta: &self.th,
            dq: &self.dq,
            dtheta: &self.dth,
        }
    }
}

/// Paper data of Sect. 2.1: B = 50, D_q = 0.1, D_θ = 1, K = 100.
fn paper_drives() -> ElasticDrives {
    ElasticDrives::uniform(1, 50.0, 100.0, 0.1, 1.0).unwrap()
}

#[test]
fn single_link_cancellation_equals_closed_form_15() {
    let link = SingleLink::default();
    let model = link.model().unwrap();
    let drives = paper_drives();
    let mut law = GravityCancellation::new(&model, &drives).unwrap();
    let (m, b, k, dq, dth, mdg0) = (link.inertia, 50.0, 100.0, 0.1, 1.0, link.mdg0());
    assert!((mdg0 - 245.25).abs() < 1e-12);
    let mut rng = SampleRng::new(1);
    for _ in 0..50 {
        let s = St::random(&mut rng, 1, 0.5);
        let (q, th, v) = (s.q[0], s.th[0], s.dq[0]);
        let closed = mdg0
            * ((1.0 - b / k * v * v) * q.sin() - b / m * mdg0 / k * q.sin() * q.cos()
                + (m * dth - b * dq) / (k * m) * v * q.cos()
                + b / m * (th - q) * q.cos());
        let tau_g = law.gravity_torque(&s.view()).unwrap()[0];
        assert!(
            (tau_g - closed).abs() <= 1e-12 * closed.abs().max(1.0),
            "(15): {tau_g} vs {closed}"
        );
        let tau = law.compute(&s.view(), &[0.7]).unwrap()[0];
        assert!((tau - tau_g - 0.7).abs() < 1e-12);
    }
}

/// Independent evaluation of (13): q̈ from M (CRBA, nalgebra LU), ∂g/∂q by central
/// differences of g, q̇ᵀ∂²g/∂q²q̇ by the second difference of g(q + s q̇).
fn tau_g_reference(model: &Model, d: &ElasticDrives, s: &St) -> Vec<f64> {
    let n = model.nv();
    let mut data = Data::new(model);
    let m = crba(model, &mut data, &s.q).unwrap().clone();
    let nle = nonlinear_effects(model, &mut data, &s.q, &s.dq)
        .unwrap()
        .clone();
    let k = d.stiffness();
    let rhs = DVector::from_fn(n, |i, _| {
        k[i] * (s.th[i] - s.q[i]) - nle[i] - d.link_damping()[i] * s.dq[i]
    });
    let qdd = m.lu().solve(&rhs).unwrap();
    let mut g_at = |x: &[f64]| gravity(model, &mut data, x).unwrap().clone();
    let h = 1e-5;
    let mut jac = DMatrix::zeros(n, n);
    for j in 0..n {
        let (mut p, mut mm) = (s.q.clone(), s.q.clone());
        p[j] += h;
        mm[j] -= h;
        jac.set_column(j, &((g_at(&p) - g_at(&mm)) / (2.0 * h)));
    }
    let v = DVector::from_column_slice(&s.dq);
    let hh = 1e-4;
    let shift = |sc: f64| {
        s.q.iter()
            .zip(&s.dq)
            .map(|(q, v)| q + sc * v)
            .collect::<Vec<_>>()
    };
    let curv = (g_at(&shift(hh)) - 2.0 * g_at(&s.q) + g_at(&shift(-hh))) / (hh * hh);
    let g = g_at(&s.q);
    let dg = &jac * &v;
    let ddg = &jac * &qdd + curv;
    (0..n)
        .map(|i| g[i] + d.motor_damping()[i] / k[i] * dg[i] + d.motor_inertia()[i] / k[i] * ddg[i])
        .collect()
}

#[test]
fn n_dof_cancellation_matches_independent_evaluation_of_13() {
    let mut rng = SampleRng::new(2);
    for model in [samples::ur5().unwrap(), samples::panda().unwrap()] {
        let n = model.nv();
        let drives = ElasticDrives::new(
            &rng.vec(n, 0.2, 1.0),
            &rng.vec(n, 200.0, 900.0),
            &rng.vec(n, 0.0, 0.5),
            &rng.vec(n, 0.0, 0.5),
        )
        .unwrap();
        let mut law = GravityCancellation::new(&model, &drives).unwrap();
        for _ in 0..5 {
            let s = St::random(&mut rng, n, 0.05);
            let reference = tau_g_reference(&model, &drives, &s);
            let ours = law.gravity_torque(&s.view()).unwrap();
            close(
                &format!("{} tau_g", model.name()),
                ours.as_slice(),
                &reference,
                1e-6,
            );
        }
    }
}

/// The slides' feedback-linearization torque (no damping) built from M, Ṁ, M̈, n, ṅ, n̈ by
/// finite differences along q(t) = q + q̇t + q̈t²/2 + q⁽³⁾t³/6:
/// τ = BK⁻¹[M v + M̈q̈ + 2Ṁq⁽³⁾ + n̈] + (M + B)q̈ + n, with
/// q̈ = M⁻¹(K(θ − q) − n), q⁽³⁾ = M⁻¹(K(θ̇ − q̇) − Ṁq̈ − ṅ).
fn fl_reference(model: &Model, d: &ElasticDrives, s: &St, v: &[f64]) -> Vec<f64> {
    let n = model.nv();
    let mut data = Data::new(model);
    let mut mn = |q: &[f64], dq: &[f64]| {
        let m = crba(model, &mut data, q).unwrap().clone();
        let nle = nonlinear_effects(model, &mut data, q, dq).unwrap().clone();
        (m, nle)
    };
    let k = DMatrix::from_diagonal(d.stiffness());
    let b = DMatrix::from_diagonal(d.motor_inertia());
    let vec = |x: &[f64]| DVector::from_column_slice(x);
    let (q, dq, th, dth) = (vec(&s.q), vec(&s.dq), vec(&s.th), vec(&s.dth));
    let (m0, n0) = mn(&s.q, &s.dq);
    let qdd = m0.clone().lu().solve(&(&k * (&th - &q) - &n0)).unwrap();
    // First pass for Ṁ, ṅ along q(t) = q + q̇t + q̈t²/2 (jerk irrelevant for first derivatives).
    let h = 1e-3;
    let path = |t: f64, q3: &DVector<f64>| {
        let qt = &q + &dq * t + &qdd * (t * t / 2.0) + q3 * (t.powi(3) / 6.0);
        let vt = &dq + &qdd * t + q3 * (t * t / 2.0);
        (qt, vt)
    };
    // 4th-order central stencils along the path.
    let mut diff = |q3: &DVector<f64>, h: f64| {
        let mut at = |t: f64| {
            let (qt, vt) = path(t, q3);
            mn(qt.as_slice(), vt.as_slice())
        };
        let (m2, n2) = at(2.0 * h);
        let (m1, n1) = at(h);
        let (p1, r1) = at(-h);
        let (p2, r2) = at(-2.0 * h);
        let d1 = |a2: &DMatrix<f64>, a1: &DMatrix<f64>, b1: &DMatrix<f64>, b2: &DMatrix<f64>| {
            (b2 - a2 + (a1 - b1) * 8.0) / (12.0 * h)
        };
        let d2 = |a2: &DMatrix<f64>,
                  a1: &DMatrix<f64>,
                  z: &DMatrix<f64>,
                  b1: &DMatrix<f64>,
                  b2: &DMatrix<f64>| {
            ((a1 + b1) * 16.0 - a2 - b2 - z * 30.0) / (12.0 * h * h)
        };
        let col = |v: &DVector<f64>| DMatrix::from_column_slice(v.len(), 1, v.as_slice());
        let (n2, n1, r1, r2) = (col(&n2), col(&n1), col(&r1), col(&r2));
        let n0m = col(&n0);
        (
            d1(&m2, &m1, &p1, &p2),
            d1(&n2, &n1, &r1, &r2),
            d2(&m2, &m1, &m0, &p1, &p2),
            d2(&n2, &n1, &n0m, &r1, &r2),
        )
    };
    let zero = DVector::zeros(n);
    let (mdot, ndot, _, _) = diff(&zero, h);
    let ndot = DVector::from_column_slice(ndot.as_slice());
    let q3 = m0
        .clone()
        .lu()
        .solve(&(&k * (&dth - &dq) - &mdot * &qdd - &ndot))
        .unwrap();
    let (mdot, _, mddot, nddot) = diff(&q3, 1e-3);
    let nddot = DVector::from_column_slice(nddot.as_slice());
    let alpha = &mddot * &qdd + &mdot * &q3 * 2.0 + nddot;
    let kinv_b = &b * k.clone().try_inverse().unwrap();
    let tau = &kinv_b * (&m0 * vec(v) + alpha) + (&m0 + &b) * &qdd + &n0;
    tau.as_slice().to_vec()
}

#[test]
fn feedback_linearization_matches_slides_formula_by_differences() {
    let mut rng = SampleRng::new(3);
    for model in [samples::ur5().unwrap(), samples::panda_arm().unwrap()] {
        let n = model.nv();
        let drives = ElasticDrives::new(
            &rng.vec(n, 0.2, 1.0),
            &rng.vec(n, 300.0, 900.0),
            &vec![0.0; n],
            &vec![0.0; n],
        )
        .unwrap();
        let mut fl =
            FeedbackLinearization::new(&model, &drives, &FlGains::from_pole(n, 10.0).unwrap())
                .unwrap();
        for _ in 0..3 {
            let mut s = St::random(&mut rng, n, 0.02);
            // Motor and link rates close to each other keep q⁽³⁾ moderate, so that the
            // finite differences of the reference stay accurate.
            s.dth = s.dq.iter().map(|v| v + rng.range(-0.05, 0.05)).collect();
            let v = rng.vec(n, -2.0, 2.0);
            let ours = fl.compute_with_input(&s.view(), &v).unwrap().clone();
            let reference = fl_reference(&model, &drives, &s, &v);
            close(
                &format!("{} FL torque", model.name()),
                ours.as_slice(),
                &reference,
                2e-6,
            );
        }
    }
}

#[test]
fn feedforward_is_consistent_with_its_own_derivatives() {
    // θ̇_d = d/dt θ_d and τ_d = Bθ̈_d + D_θθ̇_d + K(θ_d − q_d) along a smooth q_d(t).
    let model = samples::ur5().unwrap();
    let n = model.nv();
    let mut rng = SampleRng::new(4);
    let drives = ElasticDrives::new(
        &rng.vec(n, 0.2, 1.0),
        &rng.vec(n, 300.0, 900.0),
        &rng.vec(n, 0.0, 0.5),
        &rng.vec(n, 0.0, 0.5),
    )
    .unwrap();
    let mut ff = Feedforward::new(&model, &drives).unwrap();
    let amp = rng.vec(n, 0.2, 0.8);
    let sample = |t: f64| {
        let d = |k: i32| -> Vec<f64> {
            amp.iter()
                .enumerate()
                .map(|(i, a)| {
                    let w = 1.0 + 0.3 * i as f64;
                    // derivative k of a sin(w t + i)
                    a * w.powi(k)
                        * (w * t + i as f64 + k as f64 * std::f64::consts::FRAC_PI_2).sin()
                })
                .collect()
        };
        [d(0), d(1), d(2), d(3), d(4)]
    };
    let mut eval = |t: f64| {
        let s = sample(t);
        let r = Reference {
            q: &s[0],
            dq: &s[1],
            ddq: &s[2],
            d3q: &s[3],
            d4q: &s[4],
        };
        let o = ff.compute(&r).unwrap();
        (o.tau.clone(), o.theta.clone(), o.dtheta.clone(), s)
    };
    let (t0, h) = (0.37, 1e-4);
    let (tau, th, dth, s) = eval(t0);
    let (_, thp, dthp, _) = eval(t0 + h);
    let (_, thm, dthm, _) = eval(t0 - h);
    let nominal = (tau.clone(), th.clone(), dth.clone(), s.clone());
    close(
        "dtheta_d",
        dth.as_slice(),
        ((&thp - &thm) / (2.0 * h)).as_slice(),
        1e-7,
    );
    let ddth = (&dthp - &dthm) / (2.0 * h);
    let recon: Vec<f64> = (0..n)
        .map(|i| {
            drives.motor_inertia()[i] * ddth[i]
                + drives.motor_damping()[i] * dth[i]
                + drives.stiffness()[i] * (th[i] - s[0][i])
        })
        .collect();
    close(
        "tau_d = B θ̈_d + D_θ θ̇_d + K(θ_d − q_d)",
        tau.as_slice(),
        &recon,
        1e-7,
    );
    // At rest the feedforward is the static compensation: τ_d = g(q_d), θ_d = q_d + K⁻¹g(q_d).
    let z = vec![0.0; n];
    let qd = rng.vec(n, -1.0, 1.0);
    let g = gravity(&model, &mut Data::new(&model), &qd)
        .unwrap()
        .clone();
    let o = ff
        .compute(&Reference {
            q: &qd,
            dq: &z,
            ddq: &z,
            d3q: &z,
            d4q: &z,
        })
        .unwrap();
    close("static tau_d", o.tau.as_slice(), g.as_slice(), 1e-12);
    let thd: Vec<f64> = (0..n)
        .map(|i| qd[i] + g[i] / drives.stiffness()[i])
        .collect();
    close("static theta_d", o.theta.as_slice(), &thd, 1e-12);
    // Linear tracking on the nominal state returns exactly τ_d.
    let mut lt =
        LinearTracking::new(&model, &drives, &PdGains::uniform(n, 50.0, 5.0).unwrap()).unwrap();
    let (tau_d, th_d, dth_d, s) = nominal;
    let r = Reference {
        q: &s[0],
        dq: &s[1],
        ddq: &s[2],
        d3q: &s[3],
        d4q: &s[4],
    };
    let st = ElasticState {
        q: &s[0],
        theta: th_d.as_slice(),
        dq: &s[1],
        dtheta: dth_d.as_slice(),
    };
    close(
        "linear tracking on the nominal state",
        lt.compute(&st, &r).unwrap().as_slice(),
        tau_d.as_slice(),
        1e-12,
    );
}

#[test]
fn regulation_baselines_hold_their_equilibria() {
    let model = samples::ur5().unwrap();
    let n = model.nv();
    let drives = ElasticDrives::uniform(n, 0.5, 800.0, 0.0, 0.0).unwrap();
    let gains = PdGains::uniform(n, 100.0, 10.0).unwrap();
    let mut rng = SampleRng::new(5);
    let qd = rng.vec(n, -1.0, 1.0);
    let g = gravity(&model, &mut Data::new(&model), &qd)
        .unwrap()
        .clone();
    let thd: Vec<f64> = (0..n).map(|i| qd[i] + g[i] / 800.0).collect();
    let z = vec![0.0; n];
    let eq = ElasticState {
        q: &qd,
        theta: &thd,
        dq: &z,
        dtheta: &z,
    };
    // At (q_d, θ_d) at rest each compensated law outputs g(q_d): the link equation (1) holds
    // with K(θ_d − q_d) = g(q_d) and the motor equation (2) with τ = K(θ_d − q_d).
    let mut c = PdConstantGravity::new(&model, &drives, &gains, &qd).unwrap();
    close(
        "constant",
        c.compute(&eq).unwrap().as_slice(),
        g.as_slice(),
        1e-12,
    );
    close("theta_d", c.motor_reference().as_slice(), &thd, 1e-14);
    let mut o = PdOnlineGravity::new(&model, &drives, &gains, &qd).unwrap();
    close(
        "online",
        o.compute(&eq).unwrap().as_slice(),
        g.as_slice(),
        1e-12,
    );
    let mut qs = PdQuasiStatic::new(&model, &drives, &gains, &qd).unwrap();
    close(
        "quasi-static",
        qs.compute(&eq).unwrap().as_slice(),
        g.as_slice(),
        1e-9,
    );
    close(
        "q_bar(θ_d) = q_d",
        qs.quasi_static_position().as_slice(),
        &qd,
        1e-10,
    );
    let mut cpd = CancellingPd::new(&model, &drives, &gains, &qd).unwrap();
    close(
        "cancelling PD",
        cpd.compute(&eq).unwrap().as_slice(),
        g.as_slice(),
        1e-12,
    );
    close(
        "cancelling PD: τ0 = 0 at the goal",
        cpd.pd_torque().as_slice(),
        &z,
        1e-12,
    );
    close(
        "θ_d of (18)",
        cpd.motor_equilibrium().unwrap().as_slice(),
        &thd,
        1e-14,
    );
    let mut m = MotorPd::new(&model, &drives, &gains, &qd).unwrap();
    let at_qd = ElasticState {
        q: &qd,
        theta: &qd,
        dq: &z,
        dtheta: &z,
    };
    close(
        "motor PD at θ = q_d",
        m.compute(&at_qd).unwrap().as_slice(),
        &z,
        0.0,
    );
}

#[test]
fn quasi_static_newton_warm_start_and_residual() {
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    let drives = ElasticDrives::uniform(n, 0.5, 5000.0, 0.0, 0.0).unwrap();
    let gains = PdGains::uniform(n, 100.0, 10.0).unwrap();
    let mut qs = PdQuasiStatic::new(&model, &drives, &gains, &vec![0.1; n]).unwrap();
    let mut data = Data::new(&model);
    let mut total = 0;
    let steps = 200;
    for k in 0..steps {
        let t = k as f64 * 1e-3;
        let th: Vec<f64> = (0..n).map(|i| 0.5 * (t + i as f64).sin()).collect();
        total += qs.solve_quasi_static(&th).unwrap();
        let qb = qs.quasi_static_position().clone();
        let g = gravity(&model, &mut data, qb.as_slice()).unwrap();
        let r = (0..n).fold(0.0f64, |m, i| {
            m.max((g[i] + 5000.0 * (qb[i] - th[i])).abs())
        });
        assert!(r < 1e-8, "residual {r}");
        assert!(qs.residual() < 1e-8);
    }
    let mean = total as f64 / steps as f64;
    assert!(
        mean <= 2.0,
        "warm-started Newton takes {mean} iterations on average"
    );
}

#[test]
fn controllers_reject_bad_inputs_and_never_emit_nan() {
    let model = samples::ur5().unwrap();
    let n = model.nv();
    let drives = ElasticDrives::uniform(n, 0.5, 800.0, 0.1, 0.1).unwrap();
    let mut law = GravityCancellation::new(&model, &drives).unwrap();
    let z = vec![0.0; n];
    let mut bad = z.clone();
    bad[2] = f64::NAN;
    let s = ElasticState {
        q: &z,
        theta: &bad,
        dq: &z,
        dtheta: &z,
    };
    assert_eq!(
        law.compute(&s, &z).unwrap_err(),
        CtrlError::NonFinite { what: "theta" }
    );
    let s = ElasticState {
        q: &z[1..],
        theta: &z,
        dq: &z,
        dtheta: &z,
    };
    assert_eq!(
        law.compute(&s, &z).unwrap_err(),
        CtrlError::DimensionMismatch {
            what: "q",
            expected: n,
            got: n - 1
        }
    );
    let s = ElasticState {
        q: &z,
        theta: &z,
        dq: &z,
        dtheta: &z,
    };
    assert!(matches!(
        law.compute(&s, &bad),
        Err(CtrlError::NonFinite { what: "tau0" })
    ));
    // Huge but finite states overflow inside: an error, not an inf torque.
    let huge = vec![1e300; n];
    let s = ElasticState {
        q: &z,
        theta: &huge,
        dq: &huge,
        dtheta: &z,
    };
    match law.compute(&s, &z) {
        Ok(t) => assert!(t.iter().all(|x| x.is_finite())),
        Err(e) => assert!(
            matches!(e, CtrlError::NonFinite { .. } | CtrlError::Dyn(_)),
            "{e}"
        ),
    }
    // Parameter validation.
    assert!(matches!(
        ElasticDrives::uniform(n, 0.0, 1.0, 0.0, 0.0),
        Err(CtrlError::InvalidParameter { .. })
    ));
    assert!(matches!(
        ElasticDrives::uniform(n, 1.0, -1.0, 0.0, 0.0),
        Err(CtrlError::InvalidParameter { .. })
    ));
    assert!(matches!(
        ElasticDrives::uniform(n, 1.0, 1.0, -0.1, 0.0),
        Err(CtrlError::InvalidParameter { .. })
    ));
    assert!(matches!(
        ElasticDrives::uniform(n, 1.0, f64::NAN, 0.0, 0.0),
        Err(CtrlError::InvalidParameter { .. })
    ));
    assert!(matches!(
        ElasticDrives::new(&[1.0], &[1.0, 2.0], &[0.0], &[0.0]),
        Err(CtrlError::DimensionMismatch { .. })
    ));
    let wrong = ElasticDrives::uniform(n + 1, 1.0, 1.0, 0.0, 0.0).unwrap();
    assert!(matches!(
        GravityCancellation::new(&model, &wrong),
        Err(CtrlError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        PdGains::uniform(n, 0.0, 1.0),
        Err(CtrlError::InvalidParameter { .. })
    ));
    assert!(matches!(
        FlGains::new(&[1.0], &[1.0], &[1.0], &[-1.0]),
        Err(CtrlError::InvalidParameter { .. })
    ));
    // s⁴ + s³ + s² + 10 s + 1 has positive coefficients but is not Hurwitz.
    assert!(matches!(
        FlGains::new(&[1.0], &[10.0], &[1.0], &[1.0]),
        Err(CtrlError::InvalidParameter { .. })
    ));
}

#[test]
fn drives_from_toml() {
    let model = samples::panda_arm().unwrap();
    let text = r#"
        [default]
        motor_inertia = 0.5
        stiffness = 5000.0
        link_damping = 0.1
        [joints.panda_joint7]
        stiffness = 2000.0
        motor_damping = 0.2
    "#;
    let d = ElasticDrives::from_toml_str(text, &model).unwrap();
    assert_eq!(d.len(), 7);
    assert_eq!(d.stiffness()[0], 5000.0);
    assert_eq!(d.stiffness()[6], 2000.0);
    assert_eq!(d.motor_damping()[6], 0.2);
    assert_eq!(d.motor_damping()[0], 0.0);
    assert_eq!(d.link_damping()[3], 0.1);
    let e = ElasticDrives::from_toml_str(
        "[joints.nope]\nstiffness = 1.0\n[default]\nmotor_inertia = 1.0\nstiffness = 1.0",
        &model,
    )
    .unwrap_err();
    assert!(e.to_string().contains("nope"), "{e}");
    let e = ElasticDrives::from_toml_str("[default]\nmotor_inertia = 1.0", &model).unwrap_err();
    assert!(e.to_string().contains("stiffness"), "{e}");
    let e =
        ElasticDrives::from_toml_str("[default]\nmotor_inertia = 1.0\nstiffness = -3.0", &model)
            .unwrap_err();
    assert!(matches!(e, CtrlError::InvalidParameter { .. }), "{e}");
    let e = ElasticDrives::from_toml_str("[default]\nmotor_inertia = 1.0\nstifness = 3.0", &model)
        .unwrap_err();
    assert!(
        e.to_string().contains("stifness"),
        "unknown keys are errors: {e}"
    );
}
