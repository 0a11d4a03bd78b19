//! Independent plants for the variable-stiffness tests (002 slides): the K(q − θ) model and
//! the antagonistic (p, s) model, integrated by RK4 with the inputs held, and finite
//! differences along the integrated motion. Only forward dynamics (RNEA + CRBA +
//! Cholesky) is used — not the high-order RNEA of the laws under test.
#![allow(
    dead_code,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::jet::Jet;
use flex_ctrl::variable_stiffness::JointSample;
use flex_ctrl::variable_stiffness::devices::DeviceFunctions;
use flex_dyn::samples::SampleRng;
use flex_dyn::{Data, Model, forward_dynamics};

/// ẋ of the K model, x = (q, q̇, θ, θ̇, k, k̇) (6n):
/// M q̈ + N + Φk = 0, B θ̈ + K(θ − q) = τ, k̈ = β(x) + γ(x) w.
pub fn k_plant_rhs(
    model: &Model,
    data: &mut Data,
    b: &[f64],
    coeff: &dyn Fn(usize, &JointSample) -> (f64, f64),
    x: &[f64],
    tau: &[f64],
    w: &[f64],
) -> Vec<f64> {
    let n = model.nv();
    let (q, rest) = x.split_at(n);
    let (dq, rest) = rest.split_at(n);
    let (th, rest) = rest.split_at(n);
    let (dth, rest) = rest.split_at(n);
    let (k, dk) = rest.split_at(n);
    let link: Vec<f64> = (0..n).map(|i| -(q[i] - th[i]) * k[i]).collect();
    let qdd = forward_dynamics(model, data, q, dq, &link).unwrap().clone();
    let mut out = vec![0.0; 6 * n];
    for i in 0..n {
        let js = JointSample {
            q: q[i],
            dq: dq[i],
            theta: th[i],
            dtheta: dth[i],
            k: k[i],
            dk: dk[i],
        };
        let (beta, gamma) = coeff(i, &js);
        out[i] = dq[i];
        out[n + i] = qdd[i];
        out[2 * n + i] = dth[i];
        out[3 * n + i] = (tau[i] - k[i] * (th[i] - q[i])) / b[i];
        out[4 * n + i] = dk[i];
        out[5 * n + i] = beta + gamma * w[i];
    }
    out
}

/// q̈(x) of the K model (first n entries of ẋ's second block).
pub fn k_link_acc(model: &Model, data: &mut Data, x: &[f64]) -> Vec<f64> {
    let n = model.nv();
    let link: Vec<f64> = (0..n)
        .map(|i| -(x[i] - x[2 * n + i]) * x[4 * n + i])
        .collect();
    forward_dynamics(model, data, &x[..n], &x[n..2 * n], &link)
        .unwrap()
        .as_slice()
        .to_vec()
}

/// ẋ of the (p, s) model, x = (q, q̇, p, ṗ, s, ṡ):
/// M q̈ + N + F(s)g(q − p) = 0, 2B p̈ + F(s)g(p − q) = τ, B s̈ + h(q − p, s) = τ_k.
pub fn ps_plant_rhs<D: DeviceFunctions>(
    model: &Model,
    data: &mut Data,
    devices: &[D],
    b: &[f64],
    x: &[f64],
    tau: &[f64],
    tau_k: &[f64],
) -> Vec<f64> {
    let n = model.nv();
    let qdd = ps_link_acc(model, data, devices, x);
    let mut out = vec![0.0; 6 * n];
    for i in 0..n {
        let (q, p, s) = (x[i], x[2 * n + i], x[4 * n + i]);
        let d = &devices[i];
        let f: f64 = d.f(s);
        out[i] = x[n + i];
        out[n + i] = qdd[i];
        out[2 * n + i] = x[3 * n + i];
        out[3 * n + i] = (tau[i] - f * d.g(p - q)) / (2.0 * b[i]);
        out[4 * n + i] = x[5 * n + i];
        out[5 * n + i] = (tau_k[i] - d.h(q - p, s)) / b[i];
    }
    out
}

/// q̈(x) of the (p, s) model.
pub fn ps_link_acc<D: DeviceFunctions>(
    model: &Model,
    data: &mut Data,
    devices: &[D],
    x: &[f64],
) -> Vec<f64> {
    let n = model.nv();
    let link: Vec<f64> = (0..n)
        .map(|i| {
            let d = &devices[i];
            let f: f64 = d.f(x[4 * n + i]);
            -f * d.g(x[i] - x[2 * n + i])
        })
        .collect();
    forward_dynamics(model, data, &x[..n], &x[n..2 * n], &link)
        .unwrap()
        .as_slice()
        .to_vec()
}

/// Joint stiffness k = F(s)g′(q − p) of the (p, s) model.
pub fn ps_stiffness<D: DeviceFunctions>(devices: &[D], x: &[f64]) -> Vec<f64> {
    let n = devices.len();
    (0..n)
        .map(|i| {
            let d = &devices[i];
            let f: f64 = d.f(x[4 * n + i]);
            f * d.g(Jet::variable(x[i] - x[2 * n + i])).d1
        })
        .collect()
}

/// `steps` RK4 steps of size `dt` (may be negative), the state accumulated with
/// compensated (Kahan) summation to keep the round-off of the long sums out of the finite
/// differences.
pub fn rk4(f: &mut dyn FnMut(&[f64]) -> Vec<f64>, x0: &[f64], dt: f64, steps: usize) -> Vec<f64> {
    let mut x = x0.to_vec();
    let mut c = vec![0.0; x.len()];
    let add = |x: &[f64], k: &[f64], s: f64| -> Vec<f64> {
        x.iter().zip(k).map(|(a, b)| a + s * b).collect()
    };
    for _ in 0..steps {
        let k1 = f(&x);
        let k2 = f(&add(&x, &k1, dt / 2.0));
        let k3 = f(&add(&x, &k2, dt / 2.0));
        let k4 = f(&add(&x, &k3, dt));
        for i in 0..x.len() {
            let inc = dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            let y = inc - c[i];
            let t = x[i] + y;
            c[i] = (t - x[i]) - y;
            x[i] = t;
        }
    }
    x
}

/// d²/dt² obs(x(t)) at t = 0 along ẋ = f(x) (inputs held inside `f`): central second
/// differences at ±h, ±h/2, ±h/4 from RK4 trajectories, Richardson-extrapolated twice
/// (error O(h⁶)).
pub fn second_derivative_along(
    f: &mut dyn FnMut(&[f64]) -> Vec<f64>,
    obs: &mut dyn FnMut(&[f64]) -> Vec<f64>,
    x0: &[f64],
    h: f64,
    steps: usize,
) -> Vec<f64> {
    let o0 = obs(x0);
    let d: Vec<Vec<f64>> = [h, h / 2.0, h / 4.0]
        .iter()
        .map(|&hh| {
            let xp = rk4(f, x0, hh / steps as f64, steps);
            let xm = rk4(f, x0, -hh / steps as f64, steps);
            let op = obs(&xp);
            let om = obs(&xm);
            (0..o0.len())
                .map(|i| (op[i] - 2.0 * o0[i] + om[i]) / (hh * hh))
                .collect()
        })
        .collect();
    richardson(&d)
}

/// d/dt obs(x(t)) at 0 (central differences at ±h, ±h/2, ±h/4, Richardson twice).
pub fn first_derivative_along(
    f: &mut dyn FnMut(&[f64]) -> Vec<f64>,
    obs: &mut dyn FnMut(&[f64]) -> Vec<f64>,
    x0: &[f64],
    h: f64,
    steps: usize,
) -> Vec<f64> {
    let d: Vec<Vec<f64>> = [h, h / 2.0, h / 4.0]
        .iter()
        .map(|&hh| {
            let xp = rk4(f, x0, hh / steps as f64, steps);
            let xm = rk4(f, x0, -hh / steps as f64, steps);
            let op = obs(&xp);
            let om = obs(&xm);
            (0..op.len())
                .map(|i| (op[i] - om[i]) / (2.0 * hh))
                .collect()
        })
        .collect();
    richardson(&d)
}

/// Two Richardson levels for an even error expansion c₂h² + c₄h⁴ + … from D(h), D(h/2),
/// D(h/4).
fn richardson(d: &[Vec<f64>]) -> Vec<f64> {
    (0..d[0].len())
        .map(|i| {
            let r1 = (4.0 * d[1][i] - d[0][i]) / 3.0;
            let r2 = (4.0 * d[2][i] - d[1][i]) / 3.0;
            (16.0 * r2 - r1) / 15.0
        })
        .collect()
}

/// A random K-model state x_e = (q, q̇, θ, θ̇, k, k̇) (6n).
pub fn random_k_state(rng: &mut SampleRng, n: usize) -> Vec<f64> {
    let q = rng.vec(n, -1.2, 1.2);
    let dq = rng.vec(n, -1.0, 1.0);
    let phi = rng.vec(n, -0.15, 0.15);
    let th: Vec<f64> = q.iter().zip(&phi).map(|(a, b)| a - b).collect();
    let dth = rng.vec(n, -1.0, 1.0);
    let k = rng.vec(n, 20.0, 80.0);
    let dk = rng.vec(n, -10.0, 10.0);
    [q, dq, th, dth, k, dk].concat()
}

/// Max |a − b| / max(1, ‖b‖∞).
pub fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}
