//! Criterion benchmark of one simulation step: `sim_step/panda_elastic_fl` — one RK4 step
//! (dt = 1e-4 s) of the 7-DoF Panda arm with elastic joints (K = 5000, B = 0.5) under feedback
//! linearization sampled at 1 kHz, as in the `panda-elastic-fl` scenario (so the controller
//! runs on one step in ten; the plant's forward dynamics on all four RK4 stages);
//! `sim_step/setup_panda_fl` — the same step through the Setup path.
#![allow(
    missing_docs,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing
)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use flex_ctrl::{ElasticDrives, FeedbackLinearization, FlGains, Sines};
use flex_dyn::samples;
use flex_sim::rk4::{ControlMode, Sim};
use flex_sim::{ElasticPlant, LawController};

fn bench(c: &mut Criterion) {
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    let drives = ElasticDrives::uniform(n, 0.5, 5000.0, 0.0, 0.0).unwrap();
    let fl =
        FeedbackLinearization::new(&model, &drives, &FlGains::from_pole(n, 20.0).unwrap()).unwrap();
    let home = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];
    // The reference of `panda-elastic-fl`: q_home + 0.3 sin(2π·0.25 t + i) per joint.
    let phase: Vec<f64> = (0..n).map(|i| i as f64).collect();
    let reference = Sines::single(
        &home,
        &[0.3; 7],
        &[2.0 * std::f64::consts::PI * 0.25; 7],
        &phase,
    )
    .unwrap();
    let ctrl = LawController::new(fl).with_reference(reference).unwrap();
    let x0 = [home.to_vec(), home.to_vec(), vec![0.0; 7], vec![0.0; 7]].concat();
    let plant = ElasticPlant::new(&model, &drives).unwrap();
    let mut sim = Sim::new(
        plant,
        ctrl,
        &x0,
        1e-4,
        ControlMode::Sampled { period: 1e-3 },
    )
    .unwrap();
    let mut group = c.benchmark_group("sim_step");
    group.bench_function("panda_elastic_fl", |b| {
        b.iter(|| {
            sim.step().unwrap();
            black_box(sim.state());
        })
    });
    // The same closed loop through the Setup path (boxed plant and controller).
    let mut setup =
        flex_sim::Setup::from_toml_str(flex_sim::scenarios::PANDA_ELASTIC_FL_SETUP).unwrap();
    setup.run.duration = Some(1.0);
    let mut experiment = setup.build().unwrap();
    group.bench_function("setup_panda_fl", |b| {
        b.iter(|| {
            let sim = experiment.sim_mut();
            sim.step().unwrap();
            black_box(sim.state());
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
