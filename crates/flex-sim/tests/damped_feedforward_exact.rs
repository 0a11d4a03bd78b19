//! The nominal torque of `DampedFeedforward` (001 slides, "Presence of dissipative terms")
//! reproduces q_d(t) exactly on the plant with spring damping D: applied open loop to the
//! damped elastic plant started on the nominal trajectory (q_d(0), θ_d(0), q̇_d(0), θ̇_d(0)),
//! RK4 in continuous mode at dt = 1e-4, the link follows q_d to < 1e-8 rad on the planar
//! two-link arm and on the Panda arm. Without the internal dynamics (the algebraic
//! `Feedforward` of the same drives with D set to 0) it does not. Then, with a 5 % error in
//! the controllers' K on the Panda arm: torque tracking (001 "Linear control", second form)
//! against motor-only linear tracking.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::{
    DampedFeedforward, ElasticDrives, ElasticState, Feedforward, LinearTracking, PdGains,
    ReferenceSample, RestToRest, Sines, TorqueTracking, Trajectory,
};
use flex_dyn::{Data, Model, gravity, gravity_jacobian, samples};
use flex_sim::{ControlMode, Controller, ElasticFeedback, ElasticPlant, LawController, Sim};
use nalgebra::{DMatrix, DVector};

const DT: f64 = 1e-4;

/// Runs `controller` on the plant of `model` with `drives` from `x0` for `duration` seconds
/// in continuous mode; returns max_t max_j |q_j(t) − q_d,j(t)|.
fn max_error(
    model: &Model,
    drives: &ElasticDrives,
    reference: &dyn Trajectory,
    controller: impl Controller,
    x0: &[f64],
    duration: f64,
) -> f64 {
    let n = model.nv();
    let plant = ElasticPlant::new(model, drives).unwrap();
    let mut sim = Sim::new(plant, controller, x0, DT, ControlMode::Continuous).unwrap();
    let mut sample = ReferenceSample::new(n);
    let mut err = 0.0f64;
    let steps = (duration / DT).round() as usize;
    for _ in 0..steps {
        sim.step().unwrap();
        reference.sample_into(sim.t(), &mut sample).unwrap();
        let q = &sim.state()[..n];
        for (a, b) in q.iter().zip(sample.derivative(0)) {
            err = err.max((a - b).abs());
        }
    }
    err
}

/// The plant's start on the nominal trajectory of `ff` at t = 0.
fn nominal_start(ff: &mut DampedFeedforward, reference: &dyn Trajectory) -> Vec<f64> {
    let r0 = reference.sample(0.0).unwrap();
    let (th, w) = ff.initial_motor_state(0.0, &r0.view()).unwrap();
    [
        r0.derivative(0),
        th.as_slice(),
        r0.derivative(1),
        w.as_slice(),
    ]
    .concat()
}

/// τ = τ_d(t) of `ff` along `reference`, open loop (the state is not read).
fn open_loop_damped(
    mut ff: DampedFeedforward,
    reference: impl Trajectory + 'static,
) -> impl Controller {
    let n = ff.nv();
    let mut sample = ReferenceSample::new(n);
    ElasticFeedback::new(n, move |t: f64, _s: &ElasticState<'_>, u: &mut [f64]| {
        reference.sample_into(t, &mut sample)?;
        u.copy_from_slice(ff.compute(t, &sample.view())?.tau.as_slice());
        Ok(())
    })
}

/// τ = τ_d(t) of the algebraic feedforward, open loop.
fn open_loop_algebraic(
    mut ff: Feedforward,
    reference: impl Trajectory + 'static,
) -> impl Controller {
    let n = reference.nv();
    let mut sample = ReferenceSample::new(n);
    ElasticFeedback::new(n, move |t: f64, _s: &ElasticState<'_>, u: &mut [f64]| {
        reference.sample_into(t, &mut sample)?;
        u.copy_from_slice(ff.compute(&sample.view())?.tau.as_slice());
        Ok(())
    })
}

/// The same drives without spring damping.
fn undamped(d: &ElasticDrives) -> ElasticDrives {
    ElasticDrives::new(
        d.motor_inertia().as_slice(),
        d.stiffness().as_slice(),
        d.link_damping().as_slice(),
        d.motor_damping().as_slice(),
    )
    .unwrap()
}

/// (exact, without internal dynamics) errors of the open-loop nominal torque.
fn open_loop_errors<T: Trajectory + Clone + 'static>(
    model: &Model,
    drives: &ElasticDrives,
    reference: T,
    duration: f64,
) -> (f64, f64) {
    let mut ff = DampedFeedforward::new(model, drives).unwrap();
    let x0 = nominal_start(&mut ff, &reference);
    let exact = max_error(
        model,
        drives,
        &reference,
        open_loop_damped(ff, reference.clone()),
        &x0,
        duration,
    );
    let alg = Feedforward::new(model, &undamped(drives)).unwrap();
    let without = max_error(
        model,
        drives,
        &reference,
        open_loop_algebraic(alg, reference.clone()),
        &x0,
        duration,
    );
    (exact, without)
}

fn two_link_drives() -> ElasticDrives {
    ElasticDrives::new(&[0.5, 0.4], &[3000.0, 1500.0], &[0.2, 0.1], &[0.3, 0.2])
        .unwrap()
        .with_spring_damping(&[5.0, 5.0])
        .unwrap()
}

fn panda_drives(k: f64) -> ElasticDrives {
    ElasticDrives::builder(7)
        .motor_inertia(0.5)
        .stiffness(k)
        .link_damping(0.2)
        .motor_damping(0.3)
        .spring_damping(5.0)
        .build()
        .unwrap()
}

const PANDA_HOME: [f64; 7] = [0.0, -0.6, 0.0, -2.2, 0.0, 1.6, 0.8];

#[test]
fn two_link_open_loop_nominal_torque_reproduces_the_reference() {
    let model = samples::planar_two_link();
    let drives = two_link_drives();
    let rest = RestToRest::new(&[0.3, -0.5], &[1.2, 0.6], 2.0).unwrap();
    let (exact, without) = open_loop_errors(&model, &drives, rest, 3.0);
    println!(
        "two-link rest-to-rest: with internal dynamics {exact:.3e} rad, without {without:.3e} rad"
    );
    assert!(exact < 1e-8, "{exact:e}");
    assert!(without > 1e3 * exact && without > 1e-5, "{without:e}");
    let sines = Sines::single(&[0.3, -0.4], &[0.6, 0.5], &[2.0, 3.0], &[0.0, 1.0]).unwrap();
    let (exact, without) = open_loop_errors(&model, &drives, sines, 3.0);
    println!("two-link sines: with internal dynamics {exact:.3e} rad, without {without:.3e} rad");
    assert!(exact < 1e-8, "{exact:e}");
    assert!(without > 1e3 * exact && without > 1e-5, "{without:e}");
}

#[test]
fn panda_open_loop_nominal_torque_reproduces_the_reference() {
    let model = samples::panda_arm().unwrap();
    let drives = panda_drives(5000.0);
    let amp = [0.4, 0.3, 0.4, 0.3, 0.5, 0.4, 0.6];
    let omega = [1.0, 1.5, 1.2, 2.0, 1.7, 2.2, 2.5];
    let sines = Sines::single(&PANDA_HOME, &amp, &omega, &[0.0; 7]).unwrap();
    let (exact, without) = open_loop_errors(&model, &drives, sines, 3.0);
    println!("panda sines: with internal dynamics {exact:.3e} rad, without {without:.3e} rad");
    assert!(exact < 1e-8, "{exact:e}");
    assert!(without > 1e3 * exact && without > 1e-5, "{without:e}");
    let goal: Vec<f64> = PANDA_HOME.iter().zip(&amp).map(|(q, a)| q + a).collect();
    let rest = RestToRest::new(&PANDA_HOME, &goal, 2.0).unwrap();
    let (exact, without) = open_loop_errors(&model, &drives, rest, 3.0);
    println!(
        "panda rest-to-rest: with internal dynamics {exact:.3e} rad, without {without:.3e} rad"
    );
    assert!(exact < 1e-8, "{exact:e}");
    assert!(without > 1e3 * exact && without > 1e-5, "{without:e}");
}

/// Runs `controller` like [`max_error`] and also returns the final link error q − q_d.
fn errors_with_final(
    model: &Model,
    drives: &ElasticDrives,
    reference: &RestToRest,
    controller: impl Controller,
    x0: &[f64],
    duration: f64,
) -> (f64, DVector<f64>) {
    let n = model.nv();
    let plant = ElasticPlant::new(model, drives).unwrap();
    let mut sim = Sim::new(plant, controller, x0, DT, ControlMode::Continuous).unwrap();
    let mut sample = ReferenceSample::new(n);
    let mut err = 0.0f64;
    for _ in 0..(duration / DT).round() as usize {
        sim.step().unwrap();
        reference.sample_into(sim.t(), &mut sample).unwrap();
        for (a, b) in sim.state()[..n].iter().zip(sample.derivative(0)) {
            err = err.max((a - b).abs());
        }
    }
    let last = DVector::from_iterator(
        n,
        sim.state()[..n]
            .iter()
            .zip(sample.derivative(0))
            .map(|(a, b)| a - b),
    );
    (err, last)
}

/// The static link error at rest at `q_d` when the controller's stiffness is `k_c` and the
/// robot's `k_t` (uniform), linearized in the error e = q − q_d (gravity Jacobian G):
/// the link equation K_t(θ − q) = g(q) and the law at rest,
/// g(q) = g(q_d) + K_P(θ_d − θ) + K_P,J(τ_J,d − τ_J) with θ_d = q_d + g(q_d)/K_c,
/// τ_J,d = g(q_d) and τ_J = s·K_t(θ − q) (s = K_c/K_t when the law computes τ_J from the
/// state with its own K, s = 1 with a torque sensor, K_P,J = 0 for motor-only tracking), give
/// [G(1 + K_P/K_t + K_P,J s) + K_P] e = g(q_d)[K_P(1/K_c − 1/K_t) + K_P,J(1 − s)].
fn static_error(
    model: &Model,
    q_d: &[f64],
    k_t: f64,
    k_c: f64,
    kp: f64,
    kpj: f64,
    s: f64,
) -> DVector<f64> {
    let mut data = Data::new(model);
    let g = gravity(model, &mut data, q_d).unwrap().clone();
    let jac = gravity_jacobian(model, &mut data, q_d).unwrap().clone();
    let n = q_d.len();
    let a = &jac * (1.0 + kp / k_t + kpj * s) + DMatrix::identity(n, n) * kp;
    let rhs = &g * (kp * (1.0 / k_c - 1.0 / k_t) + kpj * (1.0 - s));
    a.lu().solve(&rhs).unwrap()
}

/// Torque tracking (001 "Linear control", second form) against motor-only linear tracking on
/// the Panda arm when the controllers' stiffness is 5 % too high (K_c = 1.05 K). Physics:
/// θ_d and τ_J,d come from the same wrong model, so neither law can remove the error of the
/// feedforward, and at rest the link equation fixes K(θ − q) = g(q): a torque loop on the
/// *true* joint torque is then inactive, while one on τ_J = K_c(θ − q) (computed from the
/// state with the law's K, as `TorqueTracking` does) sees a 5 % torque excess and pushes the
/// motor back by 0.05·K_P,J·g/K_P — more error, not less. The final errors match the
/// linearized static prediction ([`static_error`]), and torque tracking's error is the larger.
#[test]
fn torque_tracking_against_linear_tracking_with_a_5_percent_stiffness_error() {
    let model = samples::panda_arm().unwrap();
    let (k_t, k_c) = (5000.0, 5250.0);
    let truth = panda_drives(k_t);
    let wrong = panda_drives(k_c);
    let amp = [0.4, 0.3, 0.4, 0.3, 0.5, 0.4, 0.6];
    let goal: Vec<f64> = PANDA_HOME.iter().zip(&amp).map(|(q, a)| q + a).collect();
    let rest = RestToRest::new(&PANDA_HOME, &goal, 2.0).unwrap();
    let (kp, kd, kpj, kdj) = (1000.0, 50.0, 2.0, 2e-3);
    let motor = PdGains::uniform(7, kp, kd).unwrap();
    let torque = PdGains::uniform(7, kpj, kdj).unwrap();
    // The robot starts at rest on its true nominal trajectory (its static equilibrium).
    let mut ff = DampedFeedforward::new(&model, &truth).unwrap();
    let x0 = nominal_start(&mut ff, &rest);
    let run = |c: Box<dyn Controller>| errors_with_final(&model, &truth, &rest, c, &x0, 3.0);
    let law = |l: Box<dyn flex_ctrl::ElasticLaw + Send>| -> Box<dyn Controller> {
        Box::new(LawController::new(l).with_reference(rest.clone()).unwrap())
    };
    let (e_exact, _) = run(law(Box::new(
        LinearTracking::new(&model, &truth, &motor).unwrap(),
    )));
    let (e_lt, last_lt) = run(law(Box::new(
        LinearTracking::new(&model, &wrong, &motor).unwrap(),
    )));
    let (e_tt, last_tt) = run(law(Box::new(
        TorqueTracking::new(&model, &wrong, &motor, &torque).unwrap(),
    )));
    // The same law fed the true joint torque (a torque sensor): add back
    // K_P,J(K_c − K_t)(θ − q) + K_D,J(K_c − K_t)(θ̇ − q̇).
    let mut tt = TorqueTracking::new(&model, &wrong, &motor, &torque).unwrap();
    let mut sample = ReferenceSample::new(7);
    let reference = rest.clone();
    let sensor = ElasticFeedback::new(7, move |t: f64, s: &ElasticState<'_>, u: &mut [f64]| {
        reference.sample_into(t, &mut sample)?;
        let tau = tt.compute(t, s, &sample.view())?;
        for (j, u) in u.iter_mut().enumerate() {
            *u = tau[j]
                + kpj * (k_c - k_t) * (s.theta[j] - s.q[j])
                + kdj * (k_c - k_t) * (s.dtheta[j] - s.dq[j]);
        }
        Ok(())
    });
    let (e_sensor, last_sensor) = run(Box::new(sensor));
    println!(
        "panda, K_c = 1.05 K: max |q - q_d| linear tracking {e_lt:.3e} rad, torque tracking \
         {e_tt:.3e} rad, torque tracking on the true joint torque {e_sensor:.3e} rad \
         (linear tracking with the exact K: {e_exact:.3e} rad)"
    );
    assert!(e_exact < 1e-8, "{e_exact:e}");
    // At rest the errors are the static ones.
    let pred_lt = static_error(&model, &goal, k_t, k_c, kp, 0.0, 1.0);
    let pred_tt = static_error(&model, &goal, k_t, k_c, kp, kpj, k_c / k_t);
    let pred_sensor = static_error(&model, &goal, k_t, k_c, kp, kpj, 1.0);
    println!(
        "final |q - q_d|: linear {:.3e} (predicted {:.3e}), torque {:.3e} ({:.3e}), sensor {:.3e} ({:.3e})",
        last_lt.amax(),
        pred_lt.amax(),
        last_tt.amax(),
        pred_tt.amax(),
        last_sensor.amax(),
        pred_sensor.amax()
    );
    for (last, pred) in [
        (&last_lt, &pred_lt),
        (&last_tt, &pred_tt),
        (&last_sensor, &pred_sensor),
    ] {
        assert!(
            (last - pred).amax() < 0.05 * pred.amax(),
            "final {last} vs predicted {pred}"
        );
    }
    // With its torque computed through the wrong K, torque tracking is worse, not better;
    // on the true torque it is no better than motor-only tracking at rest.
    assert!(e_tt > 2.0 * e_lt, "{e_tt:e} vs {e_lt:e}");
    assert!(e_lt > 1e-5, "the stiffness error is visible: {e_lt:e}");
}

/// `Sim::reset` resets the law: a dynamic law restarts its internal dynamics, so a rerun from
/// t = 0 is the first run bit for bit (without it the feedforward would integrate backward
/// from the end of the first run).
#[test]
fn sim_reset_restarts_the_internal_dynamics() {
    let model = samples::planar_two_link();
    let drives = two_link_drives();
    let rest = RestToRest::new(&[0.3, -0.5], &[1.2, 0.6], 0.5).unwrap();
    let mut ff = DampedFeedforward::new(&model, &drives).unwrap();
    let x0 = nominal_start(&mut ff, &rest);
    let gains = PdGains::uniform(2, 200.0, 10.0).unwrap();
    let torque = PdGains::uniform(2, 1.0, 1e-3).unwrap();
    for law in [
        Box::new(LinearTracking::new(&model, &drives, &gains).unwrap())
            as Box<dyn flex_ctrl::ElasticLaw + Send>,
        Box::new(TorqueTracking::new(&model, &drives, &gains, &torque).unwrap()),
    ] {
        let ctrl = LawController::new(law)
            .with_reference(rest.clone())
            .unwrap();
        let plant = ElasticPlant::new(&model, &drives).unwrap();
        let mut sim = Sim::new(plant, ctrl, &x0, DT, ControlMode::Continuous).unwrap();
        let run = |sim: &mut Sim<ElasticPlant, _>| {
            for _ in 0..3000 {
                sim.step().unwrap();
            }
            sim.state().to_vec()
        };
        let first = run(&mut sim);
        sim.reset(0.0, &x0).unwrap();
        assert_eq!(run(&mut sim), first);
    }
}
