//! Verification of the constant-but-different-stiffness antagonistic law (54–56)
//! (Sect. 6 of 000_daacad520e10b47d.txt), `AntagonisticConstantCancellation`.
//!
//! Defining property: with the gravity-free twin matched on (q, q̇, q̈, q⁽³⁾, y, ẏ) — its
//! motor state solved here from the matching conditions, not from the law — the link
//! acceleration, jerk, snap and ÿ of the gravity-loaded plant under τ equal those of the
//! twin under τ₀ (nested finite differences of the plant equations).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic,
    clippy::too_many_arguments,
    clippy::needless_range_loop,
    clippy::type_complexity,
    missing_docs
)]

#[path = "antagonistic_control_plant.rs"]
mod plant;

use flex_ctrl::{
    AntagonisticConstantCancellation, AntagonisticState, ConstantAntagonisticDrives, CtrlError,
};
use flex_dyn::{Data, Model, gravity, samples};
use plant::{Plant, Rng, fd_step, max_abs, max_diff};

const MDG0: f64 = 245.25;
const M_LINK: f64 = 8.333;

/// Sect. 6.1: K₁ = 100, K₂ = 50 [N·mm/rad], the rest of Sect. 2.1 duplicated (B = 50,
/// D_θ = 1 per motor, D_q = 0.1).
fn sect61() -> ConstantAntagonisticDrives {
    ConstantAntagonisticDrives::two_motor_uniform(1, (100.0, 50.0), (50.0, 50.0), 0.1, (1.0, 1.0))
        .unwrap()
}

/// ġ = ∂g/∂q q̇ by a 4th-order central difference of g along q̇ (independent of flex-dyn's
/// recursion).
fn gravity_rate(model: &Model, q: &[f64], dq: &[f64]) -> Vec<f64> {
    let mut data = Data::new(model);
    let h = 1e-4;
    let mut g_at = |s: f64| {
        let p: Vec<f64> = q.iter().zip(dq).map(|(a, b)| a + s * b).collect();
        gravity(model, &mut data, &p).unwrap().as_slice().to_vec()
    };
    let (p1, m1, p2, m2) = (g_at(h), g_at(-h), g_at(2.0 * h), g_at(-2.0 * h));
    (0..q.len())
        .map(|k| (8.0 * (p1[k] - m1[k]) - (p2[k] - m2[k])) / (12.0 * h))
        .collect()
}

fn plant_of<'a>(model: &Model, d: &'a ConstantAntagonisticDrives) -> Plant<'a> {
    let n = model.nv();
    let k = d.stiffness().as_slice().to_vec();
    Plant::new(
        model,
        d.motors(),
        Box::new(move |i, j, phi| k[i * n + j] * phi),
        d.motor_inertia().as_slice().to_vec(),
        d.motor_damping().as_slice().to_vec(),
        d.link_damping().as_slice().to_vec(),
    )
}

struct Sample {
    q: Vec<f64>,
    th: Vec<f64>,
    dq: Vec<f64>,
    dth: Vec<f64>,
    tau0: Vec<f64>,
}

fn random_sample(n: usize, m: usize, spread: f64, rng: &mut Rng) -> Sample {
    let q = rng.vec(n, -2.0, 2.0);
    let dq = rng.vec(n, -1.0, 1.0);
    let th: Vec<f64> = (0..m * n)
        .map(|k| q[k % n] - rng.range(-spread, spread))
        .collect();
    let dth: Vec<f64> = (0..m * n)
        .map(|k| dq[k % n] - rng.range(-0.5, 0.5))
        .collect();
    let tau0 = rng.vec(m * n, -2.0, 2.0);
    Sample {
        q,
        th,
        dq,
        dth,
        tau0,
    }
}

/// Two motors, outputs y = α₁θ₁ + α₂θ₂ (50): twin from the matching conditions, then checks.
/// Returns (relative snap mismatch, relative ÿ mismatch, relative naive snap mismatch).
fn check_two_motor(
    model: &Model,
    d: &ConstantAntagonisticDrives,
    alpha: &[f64],
    x: &Sample,
    h: f64,
) -> (f64, f64, f64) {
    let n = model.nv();
    let mut ctrl = AntagonisticConstantCancellation::new(model, d, alpha).unwrap();
    let s = AntagonisticState {
        q: &x.q,
        theta: &x.th,
        dq: &x.dq,
        dtheta: &x.dth,
    };
    let tau = ctrl.compute(&s, &x.tau0).unwrap().as_slice().to_vec();
    let mut data = Data::new(model);
    let g = gravity(model, &mut data, &x.q).unwrap().as_slice().to_vec();
    let dg = gravity_rate(model, &x.q, &x.dq);
    let k = d.stiffness();
    // [[K₁, K₂], [α₁, α₂]] θ₀ = (K₁θ₁ + K₂θ₂ − g, α₁θ₁ + α₂θ₂), the same for θ̇₀ with ġ.
    let solve = |j: usize, r: (f64, f64)| {
        let (k1, k2, a1, a2) = (k[j], k[n + j], alpha[j], alpha[n + j]);
        let det = k1 * a2 - k2 * a1;
        ((a2 * r.0 - k2 * r.1) / det, (k1 * r.1 - a1 * r.0) / det)
    };
    let mut th0 = vec![0.0; 2 * n];
    let mut dth0 = vec![0.0; 2 * n];
    for j in 0..n {
        let (k1, k2, a1, a2) = (k[j], k[n + j], alpha[j], alpha[n + j]);
        let (t1, t2) = (x.th[j], x.th[n + j]);
        let p = solve(j, (k1 * t1 + k2 * t2 - g[j], a1 * t1 + a2 * t2));
        th0[j] = p.0;
        th0[n + j] = p.1;
        let (w1, w2) = (x.dth[j], x.dth[n + j]);
        let v = solve(j, (k1 * w1 + k2 * w2 - dg[j], a1 * w1 + a2 * w2));
        dth0[j] = v.0;
        dth0[n + j] = v.1;
    }
    let loaded = plant_of(model, d);
    let free_model = model.clone().with_gravity([0.0; 3]).unwrap();
    let free = plant_of(&free_model, d);
    let xl = loaded.pack(&x.q, &x.th, &x.dq, &x.dth);
    let x0 = free.pack(&x.q, &th0, &x.dq, &dth0);
    let [a, jk, sn] = loaded.link_derivatives(&xl, &tau, h);
    let [a0, j0, s0] = free.link_derivatives(&x0, &x.tau0, h);
    assert!(
        max_diff(&a, &a0) <= 1e-9 * (1.0 + max_abs(&a0)),
        "q̈ {a:?} {a0:?}"
    );
    assert!(
        max_diff(&jk, &j0) <= 1e-7 * (1.0 + max_abs(&j0)),
        "q⁽³⁾ {jk:?} {j0:?}"
    );
    let y = |x: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|j| alpha[j] * x[n + j] + alpha[n + j] * x[2 * n + j])
            .collect()
    };
    let [y1, dy1, ddy1] = loaded.output_derivatives(&y, &xl, &tau, h);
    let [y0, dy0, ddy0] = free.output_derivatives(&y, &x0, &x.tau0, h);
    assert!(max_diff(&y1, &y0) <= 1e-12 * (1.0 + max_abs(&y0)));
    assert!(max_diff(&dy1, &dy0) <= 1e-9 * (1.0 + max_abs(&dy0)));
    let naive: Vec<f64> = (0..2 * n).map(|kk| x.tau0[kk] + 0.5 * g[kk % n]).collect();
    let [_, _, sn_naive] = loaded.link_derivatives(&xl, &naive, h);
    let scale = 1.0 + max_abs(&s0).max(max_abs(&sn));
    let yscale = 1.0 + max_abs(&ddy0).max(max_abs(&ddy1));
    (
        max_diff(&sn, &s0) / scale,
        max_diff(&ddy1, &ddy0) / yscale,
        max_diff(&sn_naive, &s0) / scale,
    )
}

#[test]
fn single_link_sect61_matches_gravity_free() {
    let model = samples::single_link().unwrap();
    let d = sect61();
    let mut rng = Rng::new(21);
    for alpha in [[0.5, 0.5], [0.0, 2.0], [-1.0, 1.0], [3.0, -0.2]] {
        let mut worst: f64 = 0.0;
        for _ in 0..20 {
            let x = random_sample(1, 2, 0.5, &mut rng);
            let h = fd_step(&model, &x.q, 150.0, 50.0, 0.02);
            let (snap, ddy, naive) = check_two_motor(&model, &d, &alpha, &x, h);
            assert!(snap <= 1e-8 && ddy <= 1e-8, "α = {alpha:?}: {snap} {ddy}");
            assert!(naive > 1e3 * snap.max(1e-10), "naive {naive}");
            worst = worst.max(snap).max(ddy);
        }
        println!("single link, α = {alpha:?}: worst relative mismatch {worst:.2e}");
    }
}

#[test]
fn ur5_two_motor_matches_gravity_free() {
    let model = samples::ur5().unwrap();
    let n = model.nv();
    // SI: K₁ = 4000, K₂ = 2500 N·m/rad; B₁ = 0.4, B₂ = 0.3 kg·m²; D_θ = 0.5 / 0.8 N·m·s/rad.
    let mut k = vec![4000.0; n];
    k.extend(vec![2500.0; n]);
    let mut b = vec![0.4; n];
    b.extend(vec![0.3; n]);
    let mut dth = vec![0.5; n];
    dth.extend(vec![0.8; n]);
    let d = ConstantAntagonisticDrives::new(2, &k, &b, &vec![0.3; n], &dth).unwrap();
    let mut rng = Rng::new(22);
    let mut alpha = rng.vec(n, -1.0, 1.0);
    alpha.extend(rng.vec(n, 0.5, 1.5));
    let mut worst: f64 = 0.0;
    for _ in 0..8 {
        let x = random_sample(n, 2, 0.02, &mut rng);
        let h = fd_step(&model, &x.q, 4000.0, 0.3, 0.02);
        let (snap, ddy, naive) = check_two_motor(&model, &d, &alpha, &x, h);
        assert!(snap <= 1e-6 && ddy <= 1e-6, "{snap} {ddy}");
        assert!(naive > 1e2 * snap.max(1e-10));
        worst = worst.max(snap).max(ddy);
    }
    println!("UR5, two motors: worst relative mismatch {worst:.2e}");
}

/// α₁ = 0: τ₂g = 0 and τ₁g = g + (D_θ1/K₁)ġ + (B₁/K₁)g̈, the scalar (13) (text after (55)).
#[test]
fn alpha1_zero_is_eq13_on_the_first_motor() {
    let model = samples::single_link().unwrap();
    let d = sect61();
    let mut ctrl = AntagonisticConstantCancellation::new(&model, &d, &[0.0, 2.0]).unwrap();
    let mut rng = Rng::new(23);
    for _ in 0..100 {
        let x = random_sample(1, 2, 0.5, &mut rng);
        let s = AntagonisticState {
            q: &x.q,
            theta: &x.th,
            dq: &x.dq,
            dtheta: &x.dth,
        };
        let tau = ctrl.compute(&s, &x.tau0).unwrap().clone();
        let tg = ctrl.gravity_torque().clone();
        let (q, dq) = (x.q[0], x.dq[0]);
        let g = MDG0 * q.sin();
        let qdd = -(0.1 * dq + g + 100.0 * (q - x.th[0]) + 50.0 * (q - x.th[1])) / M_LINK;
        let dg = MDG0 * q.cos() * dq;
        let ddg = MDG0 * (q.cos() * qdd - q.sin() * dq * dq);
        let eq13 = g + 1.0 / 100.0 * dg + 50.0 / 100.0 * ddg;
        assert!((tg[0] - eq13).abs() <= 1e-10 * (1.0 + eq13.abs()));
        assert_eq!(tg[1], 0.0);
        assert_eq!(tau[1], x.tau0[1]);
    }
}

/// α = (−1, 1): in static conditions τ_ig = K_i g/(K₁ + K₂), the natural optimum (49).
#[test]
fn alpha_minus_one_one_is_natural_sharing_eq49() {
    let model = samples::single_link().unwrap();
    let d = sect61();
    let mut ctrl = AntagonisticConstantCancellation::new(&model, &d, &[-1.0, 1.0]).unwrap();
    for q in [-1.0f64, 0.3, 1.2] {
        let g = MDG0 * q.sin();
        // a forced equilibrium: g + K₁φ₁ + K₂φ₂ = 0 with φ₁ = φ₂ = −g/150
        let phi = -g / 150.0;
        let s = AntagonisticState {
            q: &[q],
            theta: &[q - phi, q - phi],
            dq: &[0.0],
            dtheta: &[0.0, 0.0],
        };
        ctrl.compute(&s, &[0.0, 0.0]).unwrap();
        assert!(ctrl.link_acceleration()[0].abs() < 1e-12);
        let tg = ctrl.gravity_torque();
        assert!((tg[0] - 100.0 / 150.0 * g).abs() < 1e-10);
        assert!((tg[1] - 50.0 / 150.0 * g).abs() < 1e-10);
        // the shares β satisfy Σ K_iβ_i = 1
        let b = ctrl.shares();
        assert!((100.0 * b[0] + 50.0 * b[1] - 1.0).abs() < 1e-15);
    }
}

#[test]
fn singular_alpha_is_rejected_at_construction() {
    let model = samples::single_link().unwrap();
    let d = sect61();
    for alpha in [[2.0, 1.0], [0.0, 0.0], [-4.0, -2.0]] {
        // K₁α₂ − K₂α₁ = 100α₂ − 50α₁ = 0
        let r = AntagonisticConstantCancellation::new(&model, &d, &alpha);
        assert!(
            matches!(r, Err(CtrlError::InvalidParameter { .. })),
            "{alpha:?}"
        );
    }
    // K₁ = K₂: the only forbidden choice is α₁ = α₂ (text after (55))
    let eq = ConstantAntagonisticDrives::two_motor_uniform(
        1,
        (80.0, 80.0),
        (50.0, 50.0),
        0.1,
        (1.0, 1.0),
    )
    .unwrap();
    assert!(AntagonisticConstantCancellation::new(&model, &eq, &[0.7, 0.7]).is_err());
    assert!(AntagonisticConstantCancellation::new(&model, &eq, &[0.7, 0.71]).is_ok());
    assert!(AntagonisticConstantCancellation::new(&model, &eq, &[f64::NAN, 1.0]).is_err());
    // weights with Σ K_i w_i = 0
    assert!(matches!(
        AntagonisticConstantCancellation::with_weights(&model, &d, &[1.0, -2.0]),
        Err(CtrlError::InvalidParameter { .. })
    ));
    // (54–55) needs two motors
    let three =
        ConstantAntagonisticDrives::new(3, &[1.0; 3], &[1.0; 3], &[0.0], &[0.0; 3]).unwrap();
    assert!(AntagonisticConstantCancellation::new(&model, &three, &[1.0; 6]).is_err());
    // sizes and parameters
    assert!(matches!(
        AntagonisticConstantCancellation::new(&model, &d, &[1.0]),
        Err(CtrlError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        ConstantAntagonisticDrives::new(2, &[1.0, -1.0], &[1.0; 2], &[0.0], &[0.0; 2]),
        Err(CtrlError::InvalidParameter { .. })
    ));
    assert!(matches!(
        ConstantAntagonisticDrives::new(0, &[], &[], &[0.0], &[]),
        Err(CtrlError::InvalidParameter { .. })
    ));
    let ur5 = samples::ur5().unwrap();
    assert!(matches!(
        AntagonisticConstantCancellation::new(&ur5, &d, &[1.0, 2.0]),
        Err(CtrlError::DimensionMismatch { .. })
    ));
}

#[test]
fn weights_reproduce_eq55() {
    let model = samples::ur5().unwrap();
    let n = model.nv();
    let mut rng = Rng::new(24);
    let k: Vec<f64> = rng.vec(2 * n, 1000.0, 5000.0);
    let b: Vec<f64> = rng.vec(2 * n, 0.1, 0.5);
    let dth: Vec<f64> = rng.vec(2 * n, 0.0, 1.0);
    let d = ConstantAntagonisticDrives::new(2, &k, &b, &vec![0.2; n], &dth).unwrap();
    let alpha = rng.vec(2 * n, -1.0, 1.0);
    // w = (α₂, −α₁)
    let mut w: Vec<f64> = alpha[n..].to_vec();
    w.extend(alpha[..n].iter().map(|a| -a));
    let mut a = AntagonisticConstantCancellation::new(&model, &d, &alpha).unwrap();
    let mut c = AntagonisticConstantCancellation::with_weights(&model, &d, &w).unwrap();
    assert!(max_diff(a.shares().as_slice(), c.shares().as_slice()) < 1e-15);
    let x = random_sample(n, 2, 0.02, &mut rng);
    let s = AntagonisticState {
        q: &x.q,
        theta: &x.th,
        dq: &x.dq,
        dtheta: &x.dth,
    };
    let ta = a.compute(&s, &x.tau0).unwrap().clone();
    let tc = c.compute(&s, &x.tau0).unwrap();
    assert!(max_diff(ta.as_slice(), tc.as_slice()) <= 1e-12 * (1.0 + max_abs(tc.as_slice())));
}

/// m = 3 motors per joint, weights w_i (corrected (56)): link snap and ÿ_k of every output
/// y_k = c_kᵀθ with c_k ⊥ β match the twin θ₀ = θ − βg, θ̇₀ = θ̇ − βġ; the shares are also
/// checked against the link condition Σ K_iβ_i = 1.
fn check_m_motor(
    model: &Model,
    d: &ConstantAntagonisticDrives,
    w: &[f64],
    x: &Sample,
    h: f64,
) -> f64 {
    let n = model.nv();
    let m = d.motors();
    let mut ctrl = AntagonisticConstantCancellation::with_weights(model, d, w).unwrap();
    let beta = ctrl.shares().as_slice().to_vec();
    let k = d.stiffness();
    for j in 0..n {
        let sum: f64 = (0..m).map(|i| k[i * n + j] * beta[i * n + j]).sum();
        assert!((sum - 1.0).abs() < 1e-12);
    }
    let s = AntagonisticState {
        q: &x.q,
        theta: &x.th,
        dq: &x.dq,
        dtheta: &x.dth,
    };
    let tau = ctrl.compute(&s, &x.tau0).unwrap().as_slice().to_vec();
    let mut data = Data::new(model);
    let g = gravity(model, &mut data, &x.q).unwrap().as_slice().to_vec();
    let dg = gravity_rate(model, &x.q, &x.dq);
    let th0: Vec<f64> = (0..m * n)
        .map(|kk| x.th[kk] - beta[kk] * g[kk % n])
        .collect();
    let dth0: Vec<f64> = (0..m * n)
        .map(|kk| x.dth[kk] - beta[kk] * dg[kk % n])
        .collect();
    let loaded = plant_of(model, d);
    let free_model = model.clone().with_gravity([0.0; 3]).unwrap();
    let free = plant_of(&free_model, d);
    let xl = loaded.pack(&x.q, &x.th, &x.dq, &x.dth);
    let x0 = free.pack(&x.q, &th0, &x.dq, &dth0);
    let [a, jk, sn] = loaded.link_derivatives(&xl, &tau, h);
    let [a0, j0, s0] = free.link_derivatives(&x0, &x.tau0, h);
    assert!(max_diff(&a, &a0) <= 1e-9 * (1.0 + max_abs(&a0)));
    assert!(max_diff(&jk, &j0) <= 1e-7 * (1.0 + max_abs(&j0)));
    // outputs orthogonal to β, per joint (m − 1 of them)
    let outputs = |x: &[f64]| -> Vec<f64> {
        let mut out = vec![];
        for j in 0..n {
            let bj: Vec<f64> = (0..m).map(|i| beta[i * n + j]).collect();
            let bb: f64 = bj.iter().map(|v| v * v).sum();
            for kk in 1..m {
                let mut c: Vec<f64> = (0..m).map(|i| if i == kk { 1.0 } else { 0.0 }).collect();
                let proj = c.iter().zip(&bj).map(|(p, q)| p * q).sum::<f64>() / bb;
                for (ci, bi) in c.iter_mut().zip(&bj) {
                    *ci -= proj * bi;
                }
                out.push((0..m).map(|i| c[i] * x[n + i * n + j]).sum());
            }
        }
        out
    };
    let [_, _, ddy] = loaded.output_derivatives(&outputs, &xl, &tau, h);
    let [_, _, ddy0] = free.output_derivatives(&outputs, &x0, &x.tau0, h);
    let scale = 1.0 + max_abs(&s0).max(max_abs(&sn));
    let yscale = 1.0 + max_abs(&ddy0);
    (max_diff(&sn, &s0) / scale).max(max_diff(&ddy, &ddy0) / yscale)
}

#[test]
fn three_motors_match_gravity_free() {
    let mut rng = Rng::new(25);
    // single link (N·mm): K = (100, 50, 80), B = (50, 40, 60), D_θ = (1, 0.5, 2)
    let model = samples::single_link().unwrap();
    let d = ConstantAntagonisticDrives::new(
        3,
        &[100.0, 50.0, 80.0],
        &[50.0, 40.0, 60.0],
        &[0.1],
        &[1.0, 0.5, 2.0],
    )
    .unwrap();
    for w in [[1.0, 1.0, 1.0], [1.0, 0.0, 0.0], [0.2, -0.5, 1.0]] {
        for _ in 0..10 {
            let x = random_sample(1, 3, 0.5, &mut rng);
            let h = fd_step(&model, &x.q, 230.0, 40.0, 0.02);
            let e = check_m_motor(&model, &d, &w, &x, h);
            assert!(e <= 1e-8, "w = {w:?}: {e}");
        }
    }
    // equal weights: static share K_i g / Σ K (natural optimum (49) for m motors)
    let mut ctrl = AntagonisticConstantCancellation::with_weights(&model, &d, &[1.0; 3]).unwrap();
    let q: f64 = 0.7;
    let g = MDG0 * q.sin();
    let phi = -g / 230.0;
    let s = AntagonisticState {
        q: &[q],
        theta: &[q - phi; 3],
        dq: &[0.0],
        dtheta: &[0.0; 3],
    };
    ctrl.compute(&s, &[0.0; 3]).unwrap();
    for (i, k) in [100.0, 50.0, 80.0].iter().enumerate() {
        assert!((ctrl.gravity_torque()[i] - k / 230.0 * g).abs() < 1e-10);
    }
    // UR5, three motors per joint
    let model = samples::ur5().unwrap();
    let n = model.nv();
    let k = rng.vec(3 * n, 1000.0, 4000.0);
    let b = rng.vec(3 * n, 0.2, 0.5);
    let dth = rng.vec(3 * n, 0.0, 1.0);
    let d = ConstantAntagonisticDrives::new(3, &k, &b, &vec![0.2; n], &dth).unwrap();
    let w = rng.vec(3 * n, 0.1, 1.0);
    let mut worst: f64 = 0.0;
    for _ in 0..5 {
        let x = random_sample(n, 3, 0.02, &mut rng);
        let h = fd_step(&model, &x.q, 12000.0, 0.2, 0.02);
        let e = check_m_motor(&model, &d, &w, &x, h);
        assert!(e <= 1e-6, "{e}");
        worst = worst.max(e);
    }
    println!("UR5, three motors: worst relative mismatch {worst:.2e}");
}

/// The printed (56), β_i = α_i/(K_iα_i − Σ_{j≠i} K_jα_j), satisfies the link condition
/// Σ K_iβ_i = 1 for m = 2 (where it is (55) with relabelled constants) but not for m = 3.
#[test]
fn printed_eq56_only_holds_for_two_motors() {
    let printed = |k: &[f64], a: &[f64]| -> Vec<f64> {
        let total: f64 = k.iter().zip(a).map(|(x, y)| x * y).sum();
        (0..k.len())
            .map(|i| a[i] / (k[i] * a[i] - (total - k[i] * a[i])))
            .collect()
    };
    let link = |k: &[f64], b: &[f64]| -> f64 { k.iter().zip(b).map(|(x, y)| x * y).sum() };
    let mut rng = Rng::new(26);
    for _ in 0..20 {
        let k = rng.vec(2, 10.0, 200.0);
        let a = rng.vec(2, -1.0, 1.0);
        let b = printed(&k, &a);
        assert!((link(&k, &b) - 1.0).abs() < 1e-9);
        // = (55) with α₁ and α₂ swapped
        let det = k[0] * a[0] - k[1] * a[1];
        assert!((b[0] - a[0] / det).abs() < 1e-9 * b[0].abs().max(1.0));
        assert!((b[1] + a[1] / det).abs() < 1e-9 * b[1].abs().max(1.0));
    }
    let k = [100.0, 50.0, 80.0];
    let b = printed(&k, &[0.01, 0.02, 0.0125]); // K_iα_i = 1 for all three
    assert!(
        (link(&k, &b) + 3.0).abs() < 1e-9,
        "Σ K_iβ_i = {}",
        link(&k, &b)
    );
}
