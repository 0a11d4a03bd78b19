//! The law adapters of flex-sim (`LawController`, `AntagonisticLawController`,
//! `VsLawController`, `SignalController`) and the shared joint plant: a closed-loop step
//! allocates nothing, the adapters give the law exactly what its own API gets, and the
//! nonlinear and antagonistic plants reduce to the elastic one with linear springs.
#![allow(unsafe_code)]
#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;

use flex_ctrl::{
    ConstantGain, Cubic, ElasticDrives, FeedbackLinearization, FlGains, GravityCancellation,
    Linear, NonlinearJoints, RestToRest, SharedTransmission, Sines, Steps, Trajectory,
    VariableStiffnessFl, VsGains, VsaCancellation, VsaJoints,
};
use flex_dyn::samples;
use flex_sim::{
    AntagonisticLawController, AntagonisticMotors, AntagonisticPlant, ControlMode, Controller,
    ElasticPlant, LawController, MotorParams, NonlinearPlant, Plant, SignalController, Sim,
    VariableStiffnessPlant, VsLawController,
};

thread_local! { static ALLOCS: Cell<u64> = const { Cell::new(0) }; }
struct Counting;
// SAFETY: forwards to `System`, counting on the current thread only.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations(f: impl FnOnce()) -> u64 {
    let before = ALLOCS.with(Cell::get);
    f();
    ALLOCS.with(Cell::get) - before
}

fn steps_allocate<P: Plant, C: Controller>(sim: &mut Sim<P, C>) -> u64 {
    sim.step().unwrap();
    allocations(|| {
        for _ in 0..200 {
            sim.step().unwrap();
        }
    })
}

#[test]
fn every_adapter_steps_without_allocating() {
    for mode in [
        ControlMode::Continuous,
        ControlMode::Sampled { period: 1e-3 },
    ] {
        // Panda arm under feedback linearization along a rest-to-rest motion.
        let model = samples::panda_arm().unwrap();
        let n = model.nv();
        let drives = ElasticDrives::uniform(n, 0.5, 5000.0, 0.0, 0.0).unwrap();
        let fl = FeedbackLinearization::new(&model, &drives, &FlGains::from_pole(n, 20.0).unwrap())
            .unwrap();
        let reference = RestToRest::new(&[0.0; 7], &[0.3; 7], 1.0).unwrap();
        let ctrl = LawController::new(fl).with_reference(reference).unwrap();
        let mut x0 = vec![0.0; 4 * n];
        x0[n + 3] = 0.01;
        let plant = ElasticPlant::new(&model, &drives).unwrap();
        let mut sim = Sim::new(plant, ctrl, &x0, 1e-4, mode).unwrap();
        assert_eq!(steps_allocate(&mut sim), 0, "LawController {mode:?}");

        // Single VSA link under (39) with the bang-bang inputs as τ₀.
        let link = samples::single_link().unwrap();
        let cubic = Cubic::new(100.0, 500.0).unwrap();
        let joints = VsaJoints::uniform(1, cubic, 50.0, 0.1, 1.0).unwrap();
        let tau_p = 0.3 * 100.0 + 500.0 * 0.027;
        let tau0 = Steps::new(
            vec![vec![tau_p + 1.0, -tau_p + 1.0], vec![tau_p, -tau_p]],
            &[0.0, 0.5],
        )
        .unwrap();
        let ctrl = AntagonisticLawController::new(VsaCancellation::new(&link, &joints).unwrap())
            .with_tau0(tau0)
            .unwrap();
        let plant = AntagonisticPlant::from_joints(&link, &joints).unwrap();
        let mut sim = Sim::new(plant, ctrl, &[0.0, 0.3, -0.3, 0.0, 0.0, 0.0], 1e-4, mode).unwrap();
        assert_eq!(
            steps_allocate(&mut sim),
            0,
            "AntagonisticLawController {mode:?}"
        );

        // Two-link variable-stiffness arm.
        let arm = samples::planar_two_link();
        let law = VariableStiffnessFl::new(
            &arm,
            &[0.05; 2],
            ConstantGain::uniform(2, 1.0).unwrap(),
            &VsGains::from_poles(2, 10.0, 10.0).unwrap(),
        )
        .unwrap();
        let q_d = Sines::single(&[0.1, 0.2], &[0.1; 2], &[1.0; 2], &[0.0; 2]).unwrap();
        let k_d = Sines::single(&[60.0, 40.0], &[5.0; 2], &[1.0; 2], &[0.0; 2]).unwrap();
        let ctrl = VsLawController::new(law, q_d, k_d).unwrap();
        let plant = VariableStiffnessPlant::new(
            &arm,
            &[0.05; 2],
            Box::new(ConstantGain::uniform(2, 1.0).unwrap()),
        )
        .unwrap();
        let x0 = [
            0.1, 0.2, 0.11, 0.2, 0.0, 0.0, 0.0, 0.0, 60.0, 40.0, 0.0, 0.0,
        ];
        let mut sim = Sim::new(plant, ctrl, &x0, 1e-4, mode).unwrap();
        assert_eq!(steps_allocate(&mut sim), 0, "VsLawController {mode:?}");

        // The open-loop twin input.
        let ctrl = SignalController::new(Sines::single(&[0.0], &[1.0], &[0.3], &[0.0]).unwrap());
        let plant = ElasticPlant::new(
            &link,
            &ElasticDrives::uniform(1, 50.0, 100.0, 0.1, 1.0).unwrap(),
        )
        .unwrap();
        let mut sim = Sim::new(plant, ctrl, &[0.0; 4], 1e-4, mode).unwrap();
        assert_eq!(steps_allocate(&mut sim), 0, "SignalController {mode:?}");
    }
}

#[test]
fn the_adapter_gives_the_law_the_state_and_the_command() {
    let link = samples::single_link().unwrap();
    let drives = ElasticDrives::uniform(1, 50.0, 100.0, 0.1, 1.0).unwrap();
    let tau0 = Sines::single(&[0.1], &[1.0], &[0.3], &[0.2]).unwrap();
    let mut ctrl = LawController::new(GravityCancellation::new(&link, &drives).unwrap())
        .with_tau0(tau0.clone())
        .unwrap();
    let x = [0.4, 0.5, -0.2, 0.3];
    let mut u = [0.0];
    ctrl.compute(1.7, &x, &mut u).unwrap();
    let mut law = GravityCancellation::new(&link, &drives).unwrap();
    let s = flex_ctrl::ElasticState::from_flat(&x, 1).unwrap();
    let t0 = tau0.sample(1.7).unwrap();
    assert_eq!(u[0], law.compute(&s, t0.derivative(0)).unwrap()[0]);
    // Wrong sizes are errors (state, trajectory), not panics.
    assert!(ctrl.compute(0.0, &x[..3], &mut u).is_err());
    let wrong = Sines::single(&[0.0; 2], &[1.0; 2], &[1.0; 2], &[0.0; 2]).unwrap();
    assert!(
        LawController::new(GravityCancellation::new(&link, &drives).unwrap())
            .with_tau0(wrong)
            .is_err()
    );
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

#[test]
fn nonlinear_and_antagonistic_plants_reduce_to_the_elastic_one() {
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    let k: Vec<f64> = (0..n).map(|i| 3000.0 + 100.0 * i as f64).collect();
    let b: Vec<f64> = (0..n).map(|i| 0.4 + 0.01 * i as f64).collect();
    let (d_q, d_th) = (vec![0.1; n], vec![0.2; n]);
    let drives = ElasticDrives::new(&b, &k, &d_q, &d_th).unwrap();
    let ts: Vec<SharedTransmission> = k
        .iter()
        .map(|k| Arc::new(Linear::new(*k).unwrap()) as SharedTransmission)
        .collect();
    let x: Vec<f64> = (0..4 * n).map(|i| 0.05 * (i as f64).sin()).collect();
    let u: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 1.0).collect();
    let mut elastic = ElasticPlant::new(&model, &drives).unwrap();
    let mut dx_e = vec![0.0; 4 * n];
    elastic.derivative(0.0, &x, &u, &mut dx_e).unwrap();

    let motors = MotorParams {
        b: b.clone(),
        d_theta: d_th.clone(),
        d_q: d_q.clone(),
    };
    let mut nonlinear = NonlinearPlant::new(&model, ts.clone(), motors).unwrap();
    let mut dx_n = vec![0.0; 4 * n];
    nonlinear.derivative(0.0, &x, &u, &mut dx_n).unwrap();
    assert!(
        max_abs_diff(&dx_e, &dx_n) < 1e-9,
        "{:e}",
        max_abs_diff(&dx_e, &dx_n)
    );
    let joints = NonlinearJoints::new(ts.clone(), &b, &d_q, &d_th).unwrap();
    let mut from_joints = NonlinearPlant::from_joints(&model, &joints).unwrap();
    from_joints.derivative(0.0, &x, &u, &mut dx_n).unwrap();
    assert!(max_abs_diff(&dx_e, &dx_n) < 1e-9);

    // Two motors with halved springs, both at θ: the link sees K(θ − q) in total, each motor
    // half of it (so twice the motor inertia and damping per pair, half each per motor).
    let half: Vec<SharedTransmission> = k
        .iter()
        .map(|k| Arc::new(Linear::new(k / 2.0).unwrap()) as SharedTransmission)
        .collect();
    let hb: Vec<f64> = b.iter().map(|b| b / 2.0).collect();
    let hd: Vec<f64> = d_th.iter().map(|d| d / 2.0).collect();
    let am = AntagonisticMotors {
        b: [hb.clone(), hb],
        d_theta: [hd.clone(), hd],
        d_q: d_q.clone(),
    };
    let mut ant = AntagonisticPlant::new(&model, [half.clone(), half], am).unwrap();
    let (q, th, dq, dth) = (&x[0..n], &x[n..2 * n], &x[2 * n..3 * n], &x[3 * n..4 * n]);
    let xa = [q, th, th, dq, dth, dth].concat();
    let ua: Vec<f64> = [u.clone(), u.clone()]
        .concat()
        .iter()
        .map(|v| v / 2.0)
        .collect();
    let mut dxa = vec![0.0; 6 * n];
    ant.derivative(0.0, &xa, &ua, &mut dxa).unwrap();
    assert!(max_abs_diff(&dxa[3 * n..4 * n], &dx_e[2 * n..3 * n]) < 1e-9);
    assert!(max_abs_diff(&dxa[4 * n..5 * n], &dx_e[3 * n..4 * n]) < 1e-9);
    assert!(max_abs_diff(&dxa[5 * n..6 * n], &dx_e[3 * n..4 * n]) < 1e-9);
    // Wrong sizes are errors.
    assert!(ant.derivative(0.0, &x, &ua, &mut dxa).is_err());
    let mut short = vec![0.0; 4 * n - 1];
    assert!(elastic.derivative(0.0, &x, &u, &mut short).is_err());
}

#[test]
fn push_style_stepping_holds_the_pushed_input() {
    let link = samples::single_link().unwrap();
    let drives = ElasticDrives::uniform(1, 50.0, 100.0, 0.1, 1.0).unwrap();
    let plant = || ElasticPlant::new(&link, &drives).unwrap();
    let constant = |u: f64| SignalController::new(flex_ctrl::Constant::new(&[u]).unwrap());
    for mode in [
        ControlMode::Continuous,
        ControlMode::Sampled { period: 1e-3 },
    ] {
        let mut pushed =
            Sim::new(plant(), flex_sim::HeldInput::new(1), &[0.0; 4], 1e-4, mode).unwrap();
        let mut first = Sim::new(plant(), constant(2.0), &[0.0; 4], 1e-4, mode).unwrap();
        for _ in 0..500 {
            pushed.step_with_input(&[2.0]).unwrap();
            first.step().unwrap();
        }
        assert_eq!(pushed.state(), first.state(), "{mode:?}");
        // A new input takes effect at once (no stale cached input), in both modes.
        let mut second = Sim::new(plant(), constant(-1.0), pushed.state(), 1e-4, mode).unwrap();
        for _ in 0..500 {
            pushed.step_with_input(&[-1.0]).unwrap();
            second.step().unwrap();
        }
        assert_eq!(pushed.state(), second.state(), "{mode:?}");
        assert_eq!(pushed.current_input().unwrap(), &[-1.0]);
        assert_eq!(allocations(|| pushed.step_with_input(&[0.5]).unwrap()), 0);
        assert!(pushed.step_with_input(&[1.0, 2.0]).is_err());
        assert!(pushed.step_with_input(&[f64::NAN]).is_err());
    }
}
