//! Motor-inertia shaping (001 slides, "Full-state feedback"): the formula against a hand
//! computation and against the slides' full-state feedback form, the torque-sensor path
//! against the state path, B_θ = B, the trait surface and the error paths.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::{
    Command, CtrlError, ElasticDrives, ElasticLaw, ElasticState, GravityCancellation,
    InertiaShaping, MotorPd, PdConstantGravity, PdGains, TorqueSensorState,
};
use flex_dyn::{Data, Model, gravity, samples};

const N: usize = 7;

fn panda() -> Model {
    samples::panda_arm().unwrap()
}

/// Distinct per-joint B, K, D_q, D_θ and spring damping D.
fn drives() -> ElasticDrives {
    let b: Vec<f64> = (0..N).map(|i| 0.3 + 0.05 * i as f64).collect();
    let k: Vec<f64> = (0..N).map(|i| 4000.0 + 300.0 * i as f64).collect();
    let dq: Vec<f64> = (0..N).map(|i| 0.1 + 0.01 * i as f64).collect();
    let dth: Vec<f64> = (0..N).map(|i| 0.2 + 0.03 * i as f64).collect();
    let ds: Vec<f64> = (0..N).map(|i| 3.0 + 0.5 * i as f64).collect();
    ElasticDrives::new(&b, &k, &dq, &dth)
        .unwrap()
        .with_spring_damping(&ds)
        .unwrap()
}

fn b_theta(d: &ElasticDrives) -> Vec<f64> {
    d.motor_inertia()
        .iter()
        .enumerate()
        .map(|(i, b)| b / (5.0 + i as f64))
        .collect()
}

struct St {
    q: Vec<f64>,
    th: Vec<f64>,
    dq: Vec<f64>,
    dth: Vec<f64>,
}

impl St {
    fn new() -> Self {
        let q: Vec<f64> = (0..N).map(|i| 0.3 * (i as f64 + 1.0).sin()).collect();
        let th = q
            .iter()
            .enumerate()
            .map(|(i, x)| x + 0.002 * (i as f64 - 3.0))
            .collect();
        let dq = (0..N).map(|i| 0.4 - 0.1 * i as f64).collect();
        let dth = (0..N).map(|i| -0.2 + 0.07 * i as f64).collect();
        Self { q, th, dq, dth }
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

fn gains() -> PdGains {
    PdGains::uniform(N, 300.0, 20.0).unwrap()
}

fn close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: sizes");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= tol * y.abs().max(1.0),
            "{what}[{i}]: {x} vs {y} (|Δ| = {:e})",
            (x - y).abs()
        );
    }
}

#[test]
fn torque_is_the_shaping_formula() {
    let model = panda();
    let d = drives();
    let bt = b_theta(&d);
    let shaped = d.clone().with_motor_inertia(&bt).unwrap();
    let qd = vec![0.4; N];
    let outer = MotorPd::new(&model, &shaped, &gains(), &qd).unwrap();
    let mut alone = outer.clone();
    let mut law = InertiaShaping::new(&d, &bt, outer).unwrap();
    let st = St::new();
    let tau = law.compute(&st.view(), &Command::at(0.0)).unwrap().clone();
    let u = alone.compute(&st.view()).unwrap().clone();
    let (b, k, dth, ds) = (
        d.motor_inertia(),
        d.stiffness(),
        d.motor_damping(),
        d.spring_damping(),
    );
    let mut want = vec![0.0; N];
    for j in 0..N {
        let tau_j = k[j] * (st.th[j] - st.q[j]);
        let dtau_j = k[j] * (st.dth[j] - st.dq[j]);
        let w = tau_j + ds[j] / k[j] * dtau_j + dth[j] * st.dth[j];
        want[j] = b[j] / bt[j] * u[j] + (1.0 - b[j] / bt[j]) * w;
        assert!((law.joint_torque()[j] - tau_j).abs() <= 1e-12 * tau_j.abs().max(1.0));
        assert!((law.joint_torque_rate()[j] - dtau_j).abs() <= 1e-12 * dtau_j.abs().max(1.0));
    }
    close(tau.as_slice(), &want, 1e-12, "tau");
    assert_eq!(law.auxiliary_input().as_slice(), u.as_slice());
    assert_eq!(law.torque().as_slice(), tau.as_slice());
    // The closed-loop motor equation of the shaped robot: B θ̈ = τ − w ⇒ B_θ θ̈ = u − w.
    for j in 0..N {
        let w =
            law.joint_torque()[j] + ds[j] / k[j] * law.joint_torque_rate()[j] + dth[j] * st.dth[j];
        let thdd = (tau[j] - w) / b[j];
        let shaped_thdd = (u[j] - w) / bt[j];
        assert!(
            (thdd - shaped_thdd).abs() <= 1e-9 * shaped_thdd.abs().max(1.0),
            "joint {j}: {thdd} vs {shaped_thdd}"
        );
    }
}

/// With D_θ = 0 and the slides' u = K_P,θ(θ_d − θ) − K_D,θ θ̇ + g(q_d), τ is the full-state
/// feedback of the slides: K_P(θ_d − θ) − K_D θ̇ + K_T[g(q_d) − τ_J] − K_S τ̇_J + g(q_d).
#[test]
fn constant_gravity_outer_gives_the_slides_full_state_feedback() {
    let model = panda();
    let base = drives();
    let d = ElasticDrives::new(
        base.motor_inertia().as_slice(),
        base.stiffness().as_slice(),
        base.link_damping().as_slice(),
        &[0.0; N],
    )
    .unwrap()
    .with_spring_damping(base.spring_damping().as_slice())
    .unwrap();
    let bt = b_theta(&d);
    let qd: Vec<f64> = (0..N).map(|i| 0.2 - 0.05 * i as f64).collect();
    let g = gains();
    let outer =
        PdConstantGravity::new(&model, &d.clone().with_motor_inertia(&bt).unwrap(), &g, &qd)
            .unwrap();
    let theta_d = outer.motor_reference().clone();
    let mut data = Data::new(&model);
    let g_d = gravity(&model, &mut data, &qd).unwrap().clone();
    let mut law = InertiaShaping::new(&d, &bt, outer).unwrap();
    let st = St::new();
    let tau = law.compute(&st.view(), &Command::at(0.0)).unwrap().clone();
    let (b, k, ds) = (d.motor_inertia(), d.stiffness(), d.spring_damping());
    let want: Vec<f64> = (0..N)
        .map(|j| {
            let r = b[j] / bt[j];
            let (kp, kd, kt, ks) = (
                r * g.kp()[j],
                r * g.kd()[j],
                r - 1.0,
                (r - 1.0) * ds[j] / k[j],
            );
            let tau_j = k[j] * (st.th[j] - st.q[j]);
            let dtau_j = k[j] * (st.dth[j] - st.dq[j]);
            kp * (theta_d[j] - st.th[j]) - kd * st.dth[j] + kt * (g_d[j] - tau_j) - ks * dtau_j
                + g_d[j]
        })
        .collect();
    close(tau.as_slice(), &want, 1e-11, "full-state feedback");
}

#[test]
fn torque_sensor_path_equals_the_state_path() {
    let model = panda();
    let d = drives();
    let bt = b_theta(&d);
    let shaped = d.clone().with_motor_inertia(&bt).unwrap();
    let st = St::new();
    let k = d.stiffness();
    let tau_j: Vec<f64> = (0..N).map(|j| k[j] * (st.th[j] - st.q[j])).collect();
    let dtau_j: Vec<f64> = (0..N).map(|j| k[j] * (st.dth[j] - st.dq[j])).collect();
    let m = TorqueSensorState {
        theta: &st.th,
        dtheta: &st.dth,
        tau_j: &tau_j,
        dtau_j: &dtau_j,
    };
    let tau0: Vec<f64> = (0..N).map(|i| 0.5 - 0.2 * i as f64).collect();
    let cmd = Command::at(0.0).with_tau0(&tau0);
    // A motor-only outer law and one that uses q, q̇ (dynamic gravity cancellation, built
    // for the shaped robot), concrete and boxed.
    let outers: Vec<Box<dyn ElasticLaw + Send>> = vec![
        Box::new(PdConstantGravity::new(&model, &shaped, &gains(), &[0.3; N]).unwrap()),
        Box::new(GravityCancellation::new(&model, &shaped).unwrap()),
    ];
    for outer in outers {
        let kind = outer.kind();
        let mut law = InertiaShaping::new(&d, &bt, outer).unwrap();
        let a = law.compute(&st.view(), &cmd).unwrap().clone();
        let ua = law.auxiliary_input().clone();
        let b = law.compute_with_torque(&m, &cmd).unwrap().clone();
        close(b.as_slice(), a.as_slice(), 1e-12, kind);
        close(law.auxiliary_input().as_slice(), ua.as_slice(), 1e-12, "u");
        assert_eq!(law.joint_torque().as_slice(), tau_j.as_slice());
        assert_eq!(law.joint_torque_rate().as_slice(), dtau_j.as_slice());
    }
    let mut concrete =
        InertiaShaping::new(&d, &bt, GravityCancellation::new(&model, &shaped).unwrap()).unwrap();
    let a = concrete.compute(&st.view(), &cmd).unwrap().clone();
    let b = concrete.compute_with_torque(&m, &cmd).unwrap().clone();
    close(
        b.as_slice(),
        a.as_slice(),
        1e-12,
        "concrete gravity cancellation",
    );
}

#[test]
fn b_theta_equal_to_b_gives_the_outer_torque_exactly() {
    let model = panda();
    let d = drives();
    let b = d.motor_inertia().as_slice().to_vec();
    let mut alone = PdConstantGravity::new(&model, &d, &gains(), &[0.1; N]).unwrap();
    let mut law = InertiaShaping::new(&d, &b, alone.clone()).unwrap();
    let st = St::new();
    let tau = law.compute(&st.view(), &Command::at(0.0)).unwrap().clone();
    assert_eq!(
        tau.as_slice(),
        alone.compute(&st.view()).unwrap().as_slice()
    );
    assert_eq!(law.shaped_drives(), &d);
}

#[test]
fn accessors_and_the_law_trait() {
    let model = panda();
    let d = drives();
    let bt = b_theta(&d);
    let shaped = d.clone().with_motor_inertia(&bt).unwrap();
    let outer = MotorPd::new(&model, &shaped, &gains(), &[0.2; N]).unwrap();
    let mut law = InertiaShaping::new(&d, &bt, outer).unwrap();
    assert_eq!(law.b_theta().as_slice(), bt.as_slice());
    assert_eq!(law.drives(), &d);
    let s = law.shaped_drives();
    assert_eq!(s.motor_inertia().as_slice(), bt.as_slice());
    assert_eq!(s.stiffness(), d.stiffness());
    assert_eq!(s.link_damping(), d.link_damping());
    assert_eq!(s.motor_damping(), d.motor_damping());
    assert_eq!(s.spring_damping(), d.spring_damping());
    assert_eq!(ElasticLaw::kind(&law), "inertia_shaping");
    assert_eq!(ElasticLaw::nv(&law), N);
    let st = St::new();
    let want = law.compute(&st.view(), &Command::at(0.0)).unwrap().clone();
    let mut out = [0.0; N];
    law.compute_into(&st.view(), &Command::at(0.0), &mut out)
        .unwrap();
    assert_eq!(out.as_slice(), want.as_slice());
    // Through a boxed trait object, and a clone.
    let mut copy = law.clone();
    let mut boxed: Box<dyn ElasticLaw + Send> = Box::new(law.clone());
    let mut out2 = [0.0; N];
    boxed
        .compute_into(&st.view(), &Command::at(0.0), &mut out2)
        .unwrap();
    assert_eq!(out2, out);
    assert_eq!(
        copy.compute(&st.view(), &Command::at(0.0))
            .unwrap()
            .as_slice(),
        want.as_slice()
    );
    // The set-point of the outer law, changed through the shaping.
    law.outer_mut().set_target(&[0.5; N]).unwrap();
    let moved = law.compute(&st.view(), &Command::at(0.0)).unwrap().clone();
    assert_ne!(moved, want);
    assert!(format!("{law:?}").contains("InertiaShaping"));
    let outer: MotorPd = law.into_outer();
    assert_eq!(outer.nv(), N);
}

/// An outer law that counts resets and returns a fixed output.
struct Fixed {
    out: Vec<f64>,
    resets: usize,
}

impl ElasticLaw for Fixed {
    fn kind(&self) -> &'static str {
        "fixed"
    }
    fn nv(&self) -> usize {
        self.out.len()
    }
    fn compute_into(
        &mut self,
        _s: &ElasticState<'_>,
        _cmd: &Command<'_>,
        tau: &mut [f64],
    ) -> flex_ctrl::Result<()> {
        tau.copy_from_slice(&self.out);
        Ok(())
    }
    fn reset(&mut self) {
        self.resets += 1;
    }
}

#[test]
fn reset_is_forwarded_and_a_bad_outer_output_is_an_error() {
    let d = drives();
    let bt = b_theta(&d);
    let mut law = InertiaShaping::new(
        &d,
        &bt,
        Fixed {
            out: vec![1.0; N],
            resets: 0,
        },
    )
    .unwrap();
    ElasticLaw::reset(&mut law);
    ElasticLaw::reset(&mut law);
    assert_eq!(law.outer().resets, 2);
    let st = St::new();
    law.compute(&st.view(), &Command::at(0.0)).unwrap();
    // A non-finite u (an outer law that does not check its output) is caught and named.
    law.outer_mut().out[3] = f64::NAN;
    assert_eq!(
        law.compute(&st.view(), &Command::at(0.0)).unwrap_err(),
        CtrlError::NonFinite {
            what: "auxiliary input u (outer law output)"
        }
    );
    // A finite u that overflows τ.
    law.outer_mut().out[3] = f64::MAX;
    assert_eq!(
        law.compute(&st.view(), &Command::at(0.0)).unwrap_err(),
        CtrlError::NonFinite { what: "torque" }
    );
    // A non-finite state is named even though this outer law never looks at it.
    law.outer_mut().out[3] = 1.0;
    let mut dq = st.dq.clone();
    dq[5] = f64::INFINITY;
    assert_eq!(
        law.compute(
            &ElasticState {
                dq: &dq,
                ..st.view()
            },
            &Command::at(0.0)
        )
        .unwrap_err(),
        CtrlError::NonFinite { what: "dq" }
    );
    // And the law still works afterwards.
    assert!(law.compute(&st.view(), &Command::at(0.0)).is_ok());
}

#[test]
fn bad_parameters_and_inputs_are_errors() {
    let model = panda();
    let d = drives();
    let bt = b_theta(&d);
    let shaped = d.clone().with_motor_inertia(&bt).unwrap();
    let outer = || MotorPd::new(&model, &shaped, &gains(), &[0.2; N]).unwrap();
    // B_θ: size, sign, finiteness (the element is named).
    assert_eq!(
        InertiaShaping::new(&d, &bt[..6], outer()).unwrap_err(),
        CtrlError::DimensionMismatch {
            what: "B_theta",
            expected: N,
            got: 6
        }
    );
    for bad in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        let mut b = bt.clone();
        b[2] = bad;
        match InertiaShaping::new(&d, &b, outer()).unwrap_err() {
            CtrlError::InvalidParameter { what, .. } => assert_eq!(what, "B_theta[2]"),
            e => panic!("B_theta = {bad}: {e:?}"),
        }
    }
    // An outer law for another number of joints.
    let ur5 = samples::ur5().unwrap();
    let small = MotorPd::new(
        &ur5,
        &ElasticDrives::uniform(6, 0.5, 5000.0, 0.0, 0.0).unwrap(),
        &PdGains::uniform(6, 10.0, 1.0).unwrap(),
        &[0.0; 6],
    )
    .unwrap();
    assert_eq!(
        InertiaShaping::new(&d, &bt, small).unwrap_err(),
        CtrlError::DimensionMismatch {
            what: "outer law (joints)",
            expected: N,
            got: 6
        }
    );

    let mut law = InertiaShaping::new(&d, &bt, outer()).unwrap();
    let st = St::new();
    let cmd = Command::at(0.0);
    let short = vec![0.0; N - 1];
    let mut nan = st.q.clone();
    nan[1] = f64::NAN;
    for (what, bad) in [("q", 0), ("theta", 1), ("dq", 2), ("dtheta", 3)] {
        let mut v = [st.q.as_slice(), &st.th, &st.dq, &st.dth];
        v[bad] = &short;
        let s = ElasticState {
            q: v[0],
            theta: v[1],
            dq: v[2],
            dtheta: v[3],
        };
        assert_eq!(
            law.compute(&s, &cmd).unwrap_err(),
            CtrlError::DimensionMismatch {
                what,
                expected: N,
                got: N - 1
            }
        );
        v[bad] = &nan;
        let s = ElasticState {
            q: v[0],
            theta: v[1],
            dq: v[2],
            dtheta: v[3],
        };
        assert_eq!(
            law.compute(&s, &cmd).unwrap_err(),
            CtrlError::NonFinite { what }
        );
    }
    // The torque-sensor measurements.
    let tj = vec![1.0; N];
    for (what, bad) in [("theta", 0), ("dtheta", 1), ("tau_j", 2), ("dtau_j", 3)] {
        let mut v = [st.th.as_slice(), &st.dth, &tj, &tj];
        v[bad] = &short;
        let m = TorqueSensorState {
            theta: v[0],
            dtheta: v[1],
            tau_j: v[2],
            dtau_j: v[3],
        };
        assert_eq!(
            law.compute_with_torque(&m, &cmd).unwrap_err(),
            CtrlError::DimensionMismatch {
                what,
                expected: N,
                got: N - 1
            }
        );
        v[bad] = &nan;
        let m = TorqueSensorState {
            theta: v[0],
            dtheta: v[1],
            tau_j: v[2],
            dtau_j: v[3],
        };
        assert_eq!(
            law.compute_with_torque(&m, &cmd).unwrap_err(),
            CtrlError::NonFinite { what }
        );
    }
    // The output buffer of compute_into.
    let mut out = [0.0; N + 1];
    assert_eq!(
        law.compute_into(&st.view(), &cmd, &mut out).unwrap_err(),
        CtrlError::DimensionMismatch {
            what: "output torque buffer",
            expected: N,
            got: N + 1
        }
    );
    // A model-based outer law's own errors come through (a tracking law without reference).
    let fl = flex_ctrl::FeedbackLinearization::new(
        &model,
        &ElasticDrives::uniform(N, 0.05, 5000.0, 0.0, 0.0).unwrap(),
        &flex_ctrl::FlGains::from_pole(N, 20.0).unwrap(),
    )
    .unwrap();
    let d0 = ElasticDrives::uniform(N, 0.5, 5000.0, 0.0, 0.0).unwrap();
    let mut fl_law = InertiaShaping::new(&d0, &[0.05; N], fl).unwrap();
    assert!(matches!(
        fl_law.compute(&st.view(), &cmd).unwrap_err(),
        CtrlError::MissingCommand { .. }
    ));
    // The law is usable after every error.
    assert!(law.compute(&st.view(), &cmd).is_ok());
}
