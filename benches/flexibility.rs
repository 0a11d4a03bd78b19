//! Criterion benchmarks of the nonlinear-flexibility and antagonistic cancellation laws of
//! 000_daacad520e10b47d.txt (README "Latency"):
//!
//! * `nonlinear_cancellation/one_link` — (26) on the single link of Sect. 4.1 (N·mm, cubic
//!   K = 100, K_c = 500, B = 50, D_q = 0.1, D_θ = 1), 64 random states cycled;
//! * `vsa_cancellation/one_joint` — (39) on the single link with two cubic transmissions
//!   (data of 4.1, pre-charge ±0.3 rad), along a smooth periodic trajectory (1024 samples
//!   at 1 kHz), so the Newton solve of (40) is warm-started as in a control loop;
//! * `vsa_cancellation/panda` — (39) on the 7-DoF Panda arm (`samples::panda_arm`, fingers
//!   locked) with an antagonistic cubic VSA at every joint: K = 300 N·m/rad,
//!   K_c = 3·10⁴ N·m/rad³ (σ(±0.1) = 1200 N·m/rad), B = 0.2 kg·m² per motor, D_θ = 0.5,
//!   D_q = 0.1 N·m·s/rad, pre-charge ±0.1 rad around the static gravity balance, smooth
//!   periodic trajectory;
//! * `vsa_newton/warm` — one warm-started `AntagonisticNewton::solve` of (40) (Fig. 6
//!   characteristic) along a slowly varying (a₁, σ_t) ∈ [−8, 8] × [210, 230];
//! * `vsa_newton/cold` — `solve_antagonistic` of the same problems from the fixed crude
//!   guess (0.3, −0.3);
//! * `antagonistic_constant/one_joint` — (54–55) on the single link of Sect. 6.1
//!   (K₁ = 100, K₂ = 50, α = (0.5, 0.5)), 64 random states cycled.
#![allow(
    missing_docs,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::f64::consts::PI;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use flex_ctrl::{
    AntagonisticConstantCancellation, AntagonisticNewton, AntagonisticState,
    ConstantAntagonisticDrives, Cubic, ElasticState, NewtonOptions, NonlinearCancellation,
    NonlinearJoints, Transmission, VsaCancellation, VsaJoints, solve_antagonistic,
};
use flex_dyn::samples::{self, SampleRng};
use flex_dyn::{Data, Model, gravity};

/// Samples of one period of the smooth trajectories.
const PERIOD: usize = 1024;

fn bench_nonlinear(c: &mut Criterion) {
    let mut group = c.benchmark_group("nonlinear_cancellation");
    let model = samples::single_link().unwrap();
    let joints =
        NonlinearJoints::uniform(1, Cubic::new(100.0, 500.0).unwrap(), 50.0, 0.1, 1.0).unwrap();
    let mut ctrl = NonlinearCancellation::new(&model, &joints).unwrap();
    let mut rng = SampleRng::new(3);
    let st: Vec<[f64; 5]> = (0..64)
        .map(|_| {
            let q = rng.range(-3.0, 3.0);
            let dq = rng.range(-2.0, 2.0);
            [
                q,
                q - rng.range(-0.3, 0.3),
                dq,
                dq - rng.range(-1.0, 1.0),
                rng.range(-5.0, 5.0),
            ]
        })
        .collect();
    let mut k = 0usize;
    group.bench_function("one_link", |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            let x = &st[k];
            let s = ElasticState {
                q: &x[0..1],
                theta: &x[1..2],
                dq: &x[2..3],
                dtheta: &x[3..4],
            };
            black_box(ctrl.compute(&s, &x[4..5]).unwrap());
        })
    });
    group.finish();
}

/// d with τ_e(p + d) + τ_e(d − p) = −g (static balance of gravity around the pre-charge).
fn balance_shift(t: &dyn Transmission, p: f64, g: f64) -> f64 {
    let (mut lo, mut hi) = (-2.0, 2.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t.torque(p + mid).unwrap() + t.torque(mid - p).unwrap() + g < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

struct VsaTrajectory {
    q: Vec<Vec<f64>>,
    th: Vec<Vec<f64>>,
    dq: Vec<Vec<f64>>,
    dth: Vec<Vec<f64>>,
}

/// One period of a smooth joint trajectory (1 kHz, period `PERIOD` samples) with
/// deformations around the pre-charged gravity balance.
fn vsa_trajectory(model: &Model, t: &dyn Transmission, p: f64, amplitude: f64) -> VsaTrajectory {
    let n = model.nv();
    let mut data = Data::new(model);
    let w = 2.0 * PI / (PERIOD as f64 * 1e-3);
    let mut tr = VsaTrajectory {
        q: vec![],
        th: vec![],
        dq: vec![],
        dth: vec![],
    };
    for k in 0..PERIOD {
        let time = k as f64 * 1e-3;
        let q: Vec<f64> = (0..n)
            .map(|j| amplitude * (w * time + j as f64).sin())
            .collect();
        let dq: Vec<f64> = (0..n)
            .map(|j| amplitude * w * (w * time + j as f64).cos())
            .collect();
        let g = gravity(model, &mut data, &q).unwrap().clone();
        let mut th = vec![0.0; 2 * n];
        let mut dth = vec![0.0; 2 * n];
        for j in 0..n {
            let d = balance_shift(t, p, g[j]);
            let wig = 0.01 * (2.0 * w * time + j as f64).sin();
            th[j] = q[j] - (p + d + wig);
            th[n + j] = q[j] - (-p + d - 0.5 * wig);
            dth[j] = dq[j] - 0.02 * w * (2.0 * w * time + j as f64).cos();
            dth[n + j] = dq[j] + 0.01 * w * (2.0 * w * time + j as f64).cos();
        }
        tr.q.push(q);
        tr.th.push(th);
        tr.dq.push(dq);
        tr.dth.push(dth);
    }
    tr
}

fn bench_vsa(c: &mut Criterion) {
    let mut group = c.benchmark_group("vsa_cancellation");
    let cases = [
        (
            "one_joint",
            samples::single_link().unwrap(),
            Cubic::new(100.0, 500.0).unwrap(),
            (50.0, 0.1, 1.0),
            0.3,
            0.3,
        ),
        (
            "panda",
            samples::panda_arm().unwrap(),
            Cubic::new(300.0, 3.0e4).unwrap(),
            (0.2, 0.1, 0.5),
            0.1,
            0.8,
        ),
    ];
    for (name, model, t, (b, d_q, d_theta), p, amplitude) in cases {
        let n = model.nv();
        let joints = VsaJoints::uniform(n, t, b, d_q, d_theta).unwrap();
        let mut ctrl = VsaCancellation::new(&model, &joints).unwrap();
        let tr = vsa_trajectory(&model, &t, p, amplitude);
        let tau0 = vec![0.1; 2 * n];
        let mut k = 0usize;
        group.bench_function(name, |bch| {
            bch.iter(|| {
                k = (k + 1) % PERIOD;
                let s = AntagonisticState {
                    q: &tr.q[k],
                    theta: &tr.th[k],
                    dq: &tr.dq[k],
                    dtheta: &tr.dth[k],
                };
                black_box(ctrl.compute(&s, &tau0).unwrap());
            })
        });
        eprintln!(
            "vsa_cancellation/{name}: mean Newton iterations per joint solve {:.2}",
            ctrl.mean_iterations()
        );
    }
    group.finish();
}

fn bench_newton(c: &mut Criterion) {
    let mut group = c.benchmark_group("vsa_newton");
    let t = Cubic::new(100.0, 500.0).unwrap();
    // Slowly varying right-hand sides of (40): one period of PERIOD samples.
    let rhs: Vec<(f64, f64)> = (0..PERIOD)
        .map(|k| {
            let s = 2.0 * PI * k as f64 / PERIOD as f64;
            (8.0 * s.sin(), 220.0 + 10.0 * (2.0 * s).cos())
        })
        .collect();
    let mut solver = AntagonisticNewton::new(NewtonOptions::default());
    let mut k = 0usize;
    group.bench_function("warm", |b| {
        b.iter(|| {
            k = (k + 1) % PERIOD;
            let (a1, st) = rhs[k];
            black_box(solver.solve(&t, a1, st, (0.1, -0.02)).unwrap());
        })
    });
    eprintln!(
        "vsa_newton/warm: mean iterations {:.2}",
        solver.mean_iterations()
    );
    let (mut iterations, mut solves) = (0usize, 0usize);
    let mut k = 0usize;
    group.bench_function("cold", |b| {
        b.iter(|| {
            k = (k + 1) % PERIOD;
            let (a1, st) = rhs[k];
            let s = solve_antagonistic(&t, a1, st, (0.3, -0.3)).unwrap();
            iterations += s.iterations;
            solves += 1;
            black_box(s);
        })
    });
    eprintln!(
        "vsa_newton/cold: mean iterations {:.2}",
        iterations as f64 / solves.max(1) as f64
    );
    group.finish();
}

fn bench_constant(c: &mut Criterion) {
    let mut group = c.benchmark_group("antagonistic_constant");
    let model = samples::single_link().unwrap();
    let d = ConstantAntagonisticDrives::two_motor_uniform(
        1,
        (100.0, 50.0),
        (50.0, 50.0),
        0.1,
        (1.0, 1.0),
    )
    .unwrap();
    let mut ctrl = AntagonisticConstantCancellation::new(&model, &d, &[0.5, 0.5]).unwrap();
    let mut rng = SampleRng::new(5);
    let st: Vec<[f64; 8]> = (0..64)
        .map(|_| {
            let q = rng.range(-3.0, 3.0);
            let dq = rng.range(-2.0, 2.0);
            [
                q,
                q - rng.range(-0.5, 0.5),
                q - rng.range(-0.5, 0.5),
                dq,
                dq - rng.range(-1.0, 1.0),
                dq - rng.range(-1.0, 1.0),
                (2.0 * PI * rng.uniform()).sin(),
                (2.0 * PI * rng.uniform()).sin(),
            ]
        })
        .collect();
    let mut k = 0usize;
    group.bench_function("one_joint", |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            let x = &st[k];
            let s = AntagonisticState {
                q: &x[0..1],
                theta: &x[1..3],
                dq: &x[3..4],
                dtheta: &x[4..6],
            };
            black_box(ctrl.compute(&s, &x[6..8]).unwrap());
        })
    });
    group.finish();
}

criterion_group!(
    benches,
    bench_nonlinear,
    bench_vsa,
    bench_newton,
    bench_constant
);
criterion_main!(benches);
