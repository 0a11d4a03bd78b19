//! Criterion benchmarks of the variable-stiffness feedback linearization (002 slides,
//! "Feedback Linearized Model", "Control Strategy"; README "Latency").
//!
//! `variable_stiffness_fl/two_link` — the tracking law (outer loop + static feedback) on the
//! planar two-link arm with stiffness model 2 (k̈ = β + γτ_k, `ConstantGain`). Beside it:
//! model 1 (dynamic extension), the 7-DoF Panda arm, the (p, s) law with the Palli device,
//! and one RNEA on the two-link arm for the ratio. Inputs: 64 random states cycled.
#![allow(
    missing_docs,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing
)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use flex_ctrl::Reference;
use flex_ctrl::variable_stiffness::devices::PalliExponential;
use flex_ctrl::variable_stiffness::{
    AntagonisticFl, ConstantGain, DirectStiffness, PsState, StiffnessDynamics, VariableStiffnessFl,
    VsGains, VsReference, VsState,
};
use flex_dyn::samples::{self, SampleRng};
use flex_dyn::{Data, Model, rnea};

/// 64 states x_e = (q, q̇, θ, θ̇, k, k̇) and references (q_d … q_d⁽⁴⁾, k_d, k̇_d, k̈_d).
struct Samples {
    x: Vec<[Vec<f64>; 6]>,
    r: Vec<[Vec<f64>; 8]>,
}

fn samples_for(n: usize) -> Samples {
    let mut rng = SampleRng::new(5);
    let mut x = Vec::new();
    let mut r = Vec::new();
    for _ in 0..64 {
        let q = rng.vec(n, -1.5, 1.5);
        let th = q.iter().map(|v| v - rng.range(-0.05, 0.05)).collect();
        x.push([
            q,
            rng.vec(n, -1.0, 1.0),
            th,
            rng.vec(n, -1.0, 1.0),
            rng.vec(n, 20.0, 80.0),
            rng.vec(n, -5.0, 5.0),
        ]);
        r.push([
            rng.vec(n, -1.5, 1.5),
            rng.vec(n, -1.0, 1.0),
            rng.vec(n, -1.0, 1.0),
            rng.vec(n, -1.0, 1.0),
            rng.vec(n, -1.0, 1.0),
            rng.vec(n, 20.0, 80.0),
            rng.vec(n, -5.0, 5.0),
            rng.vec(n, -5.0, 5.0),
        ]);
    }
    Samples { x, r }
}

fn state(x: &[Vec<f64>; 6]) -> VsState<'_> {
    VsState {
        q: &x[0],
        dq: &x[1],
        theta: &x[2],
        dtheta: &x[3],
        k: &x[4],
        dk: &x[5],
    }
}

fn reference(r: &[Vec<f64>; 8]) -> VsReference<'_> {
    VsReference {
        link: Reference {
            q: &r[0],
            dq: &r[1],
            ddq: &r[2],
            d3q: &r[3],
            d4q: &r[4],
        },
        k: &r[5],
        dk: &r[6],
        ddk: &r[7],
    }
}

fn bench_law<S: StiffnessDynamics>(
    c: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: &str,
    model: &Model,
    st: S,
) {
    let n = model.nv();
    let sm = samples_for(n);
    let gains = VsGains::from_poles(n, 10.0, 10.0).unwrap();
    let mut law = VariableStiffnessFl::new(model, &vec![0.1; n], st, &gains).unwrap();
    let mut k = 0usize;
    c.bench_function(id, |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            let cmd = law
                .compute(black_box(&state(&sm.x[k])), black_box(&reference(&sm.r[k])))
                .unwrap();
            black_box(cmd.tau[0]);
        })
    });
}

fn bench(c: &mut Criterion) {
    let two = samples::planar_two_link();
    let arm = samples::panda_arm().unwrap();
    let mut group = c.benchmark_group("variable_stiffness_fl");
    bench_law(
        &mut group,
        "two_link",
        &two,
        ConstantGain::uniform(2, 5.0).unwrap(),
    );
    bench_law(&mut group, "two_link_model1", &two, DirectStiffness);
    bench_law(
        &mut group,
        "panda_arm",
        &arm,
        ConstantGain::uniform(7, 5.0).unwrap(),
    );
    group.finish();

    let mut group = c.benchmark_group("antagonistic_fl");
    let sm = samples_for(2);
    let gains = VsGains::from_poles(2, 10.0, 10.0).unwrap();
    let mut law = AntagonisticFl::new(
        &two,
        vec![PalliExponential::default(); 2],
        &[0.02; 2],
        &gains,
    )
    .unwrap();
    let s = vec![0.3, 0.4];
    let mut k = 0usize;
    group.bench_function("two_link_palli", |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            let x = &sm.x[k];
            let xp = PsState {
                q: &x[0],
                dq: &x[1],
                p: &x[2],
                dp: &x[3],
                s: &s,
                ds: &x[5],
            };
            let cmd = law
                .compute(black_box(&xp), black_box(&reference(&sm.r[k])))
                .unwrap();
            black_box(cmd.tau[0]);
        })
    });
    group.finish();

    let mut group = c.benchmark_group("variable_stiffness_ref");
    let mut data = Data::new(&two);
    let mut k = 0usize;
    group.bench_function("rnea_two_link", |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            let x = &sm.x[k];
            black_box(rnea(&two, &mut data, &x[0], &x[1], &x[3]).unwrap());
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
