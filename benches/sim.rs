//! Criterion benchmark of one simulation step: `sim_step/panda_elastic_fl` — one RK4 step
//! (dt = 1e-4 s) of the 7-DoF Panda arm with elastic joints (K = 5000, B = 0.5) under feedback
//! linearization sampled at 1 kHz, as in the `panda-elastic-fl` scenario (so the controller
//! runs on one step in ten; the plant's forward dynamics on all four RK4 stages).
#![allow(
    missing_docs,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing
)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use flex_ctrl::{ElasticDrives, ElasticState, FeedbackLinearization, FlGains, Reference};
use flex_dyn::samples;
use flex_sim::rk4::{ControlMode, Sim};
use flex_sim::{ElasticFeedback, ElasticPlant};

fn bench(c: &mut Criterion) {
    let model = samples::panda_arm().unwrap();
    let n = model.nv();
    let drives = ElasticDrives::uniform(n, 0.5, 5000.0, 0.0, 0.0).unwrap();
    let mut fl =
        FeedbackLinearization::new(&model, &drives, &FlGains::from_pole(n, 20.0).unwrap()).unwrap();
    let home = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];
    let mut qd = [[0.0; 7]; 5];
    let ctrl = ElasticFeedback::new(n, move |t, s: &ElasticState<'_>, u: &mut [f64]| {
        for i in 0..7 {
            let w = 2.0 * std::f64::consts::PI * 0.25;
            for (k, d) in qd.iter_mut().enumerate() {
                let arg = w * t + i as f64 + k as f64 * std::f64::consts::FRAC_PI_2;
                d[i] = 0.3 * w.powi(k as i32) * arg.sin() + if k == 0 { home[i] } else { 0.0 };
            }
        }
        let r = Reference {
            q: &qd[0],
            dq: &qd[1],
            ddq: &qd[2],
            d3q: &qd[3],
            d4q: &qd[4],
        };
        u.copy_from_slice(fl.compute(s, &r)?.as_slice());
        Ok(())
    });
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
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
