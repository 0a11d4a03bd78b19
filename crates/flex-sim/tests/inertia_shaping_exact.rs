//! Motor-inertia shaping is exact (001 slides, "Full-state feedback", generalized to
//! D_θ ≠ 0): the Panda arm with motor inertia B under `InertiaShaping(B_θ, outer)` moves
//! exactly like the Panda arm with motor inertia B_θ under `outer` alone — simulated side by
//! side (TwinSim, continuous control, RK4 at 1e-4 s), max |Δq| < 1e-9 rad over 3 s, for a
//! motor PD and a PD with constant gravity compensation, without and with spring damping D.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::{ElasticDrives, ElasticLaw, InertiaShaping, MotorPd, PdConstantGravity, PdGains};
use flex_dyn::{Model, samples};
use flex_sim::scenarios::static_motor_positions;
use flex_sim::{ControlMode, ElasticPlant, LawController, Sim, TwinSim};

const DT: f64 = 1e-4;
const DURATION: f64 = 3.0;
const B: f64 = 0.5;
const B_THETA: f64 = B / 10.0;
const K: f64 = 5000.0;

#[derive(Clone, Copy, Debug)]
enum Outer {
    MotorPd,
    PdConstantGravity,
}

fn q0() -> Vec<f64> {
    vec![0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8]
}

fn drives(n: usize, spring_damping: f64) -> ElasticDrives {
    ElasticDrives::builder(n)
        .motor_inertia(B)
        .stiffness(K)
        .link_damping(0.1)
        .motor_damping(0.3)
        .spring_damping(spring_damping)
        .build()
        .unwrap()
}

/// The outer law, built for the drives it controls (the shaped ones).
fn outer(kind: Outer, model: &Model, drives: &ElasticDrives) -> Box<dyn ElasticLaw + Send> {
    let n = model.nv();
    // Set-point away from the start.
    let q_d: Vec<f64> = q0()
        .iter()
        .enumerate()
        .map(|(i, q)| q + 0.3 * if i % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let gains = PdGains::uniform(n, 200.0, 10.0).unwrap();
    match kind {
        Outer::MotorPd => Box::new(MotorPd::new(model, drives, &gains, &q_d).unwrap()),
        Outer::PdConstantGravity => {
            Box::new(PdConstantGravity::new(model, drives, &gains, &q_d).unwrap())
        }
    }
}

fn x0(model: &Model) -> Vec<f64> {
    let q = q0();
    let th = static_motor_positions(model, &q, &vec![K; q.len()]).unwrap();
    [q, th, vec![0.0; 2 * model.nv()]].concat()
}

/// max over every step of max_j |q_a − q_b| between `robot` (B, shaped to B_θ) and its
/// twin, and the largest excursion max |q − q₀| of the robot.
fn run<C1, C2>(twin: &mut TwinSim<ElasticPlant, C1, ElasticPlant, C2>, n: usize) -> (f64, f64)
where
    C1: flex_sim::Controller,
    C2: flex_sim::Controller,
{
    let start = twin.robot.state()[..n].to_vec();
    let (mut dq, mut travel) = (0.0f64, 0.0f64);
    let steps = (DURATION / DT).round() as usize;
    for _ in 0..steps {
        twin.step().unwrap();
        let (a, b) = (&twin.robot.state()[..n], &twin.twin.state()[..n]);
        for j in 0..n {
            dq = dq.max((a[j] - b[j]).abs());
            travel = travel.max((a[j] - start[j]).abs());
        }
    }
    (dq, travel)
}

fn shaped_equals_the_light_robot(kind: Outer, spring_damping: f64) -> f64 {
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    assert_eq!(n, 7);
    let heavy = drives(n, spring_damping);
    let b_theta = vec![B_THETA; n];
    // The shaped robot: B under InertiaShaping around the outer law built for B_θ (the
    // drives `shaped_drives()` returns).
    let light = heavy.clone().with_motor_inertia(&b_theta).unwrap();
    let shaping = InertiaShaping::new(&heavy, &b_theta, outer(kind, &model, &light)).unwrap();
    assert_eq!(shaping.shaped_drives(), &light);
    let x0 = x0(&model);
    let mode = ControlMode::Continuous;
    let robot = Sim::new(
        ElasticPlant::new(&model, &heavy).unwrap(),
        LawController::new(shaping),
        &x0,
        DT,
        mode,
    )
    .unwrap();
    let reference = Sim::new(
        ElasticPlant::new(&model, &light).unwrap(),
        LawController::new(outer(kind, &model, &light)),
        &x0,
        DT,
        mode,
    )
    .unwrap();
    let mut pair = TwinSim::new(robot, reference).unwrap();
    let (dq, travel) = run(&mut pair, n);
    println!(
        "{kind:?}, D = {spring_damping}: max |Δq| = {dq:.3e} rad over {DURATION} s \
         (largest excursion {travel:.3} rad)"
    );
    assert!(
        travel > 0.1,
        "{kind:?}: the arm must move (max |q − q0| = {travel})"
    );
    assert!(
        dq < 1e-9,
        "{kind:?}, D = {spring_damping}: max |Δq| = {dq:e}"
    );
    dq
}

#[test]
fn pd_constant_gravity_without_spring_damping() {
    shaped_equals_the_light_robot(Outer::PdConstantGravity, 0.0);
}

#[test]
fn pd_constant_gravity_with_spring_damping() {
    shaped_equals_the_light_robot(Outer::PdConstantGravity, 5.0);
}

#[test]
fn motor_pd_without_spring_damping() {
    shaped_equals_the_light_robot(Outer::MotorPd, 0.0);
}

#[test]
fn motor_pd_with_spring_damping() {
    shaped_equals_the_light_robot(Outer::MotorPd, 5.0);
}

/// The comparison is not vacuous: the heavy robot under the outer law alone (no shaping)
/// moves differently from the light one.
#[test]
fn without_shaping_the_heavy_robot_differs() {
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    let heavy = drives(n, 5.0);
    let light = heavy.clone().with_motor_inertia(&vec![B_THETA; n]).unwrap();
    let x0 = x0(&model);
    let mode = ControlMode::Continuous;
    let kind = Outer::PdConstantGravity;
    let robot = Sim::new(
        ElasticPlant::new(&model, &heavy).unwrap(),
        LawController::new(outer(kind, &model, &heavy)),
        &x0,
        DT,
        mode,
    )
    .unwrap();
    let reference = Sim::new(
        ElasticPlant::new(&model, &light).unwrap(),
        LawController::new(outer(kind, &model, &light)),
        &x0,
        DT,
        mode,
    )
    .unwrap();
    let mut pair = TwinSim::new(robot, reference).unwrap();
    let (dq, _) = run(&mut pair, n);
    println!("no shaping: max |Δq| = {dq:.3e} rad");
    assert!(
        dq > 1e-3,
        "B and B_θ robots must differ without shaping: {dq:e}"
    );
}
