//! Test support (also compiled as an empty test target): an independent model of the plants
//! of Sects. 4–6 of 000_daacad520e10b47d.txt with m motors per joint,
//!
//! ```text
//! M(q)q̈ + c + g + D_q q̇ + Σ_i τ_e,i(q − θ_i) = 0,   B_i θ̈_i + D_θ,i θ̇_i − τ_e,i(q − θ_i) = τ_i,
//! ```
//!
//! written directly with `flex_dyn::forward_dynamics`, and time derivatives of outputs along
//! its vector field by nested 4th-order central finite differences (Lie derivatives): for a
//! fixed input τ, q⁽³⁾ = L_f q̈(x), q⁽⁴⁾ = L_f² q̈(x), etc. Nothing here uses the controllers.
#![allow(dead_code, missing_docs)]
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::cell::RefCell;

use flex_ctrl::Transmission;
use flex_dyn::{Data, Model, forward_dynamics};

/// τ_e of motor i at joint j as a function of φ.
pub type Elastic<'a> = Box<dyn Fn(usize, usize, f64) -> f64 + 'a>;

pub struct Plant<'a> {
    pub model: Model,
    data: RefCell<Data>,
    pub n: usize,
    pub m: usize,
    pub tau_e: Elastic<'a>,
    /// m·n, motor-major.
    pub b: Vec<f64>,
    /// m·n, motor-major.
    pub d_theta: Vec<f64>,
    /// n.
    pub d_q: Vec<f64>,
}

impl<'a> Plant<'a> {
    pub fn new(
        model: &Model,
        m: usize,
        tau_e: Elastic<'a>,
        b: Vec<f64>,
        d_theta: Vec<f64>,
        d_q: Vec<f64>,
    ) -> Self {
        let n = model.nv();
        assert_eq!(b.len(), m * n);
        assert_eq!(d_theta.len(), m * n);
        assert_eq!(d_q.len(), n);
        Self {
            model: model.clone(),
            data: RefCell::new(Data::new(model)),
            n,
            m,
            tau_e,
            b,
            d_theta,
            d_q,
        }
    }

    /// The same plant without gravity (the target system of the text).
    pub fn gravity_free(&self, tau_e: Elastic<'a>) -> Self {
        let model = self.model.clone().with_gravity([0.0, 0.0, 0.0]).unwrap();
        Self::new(
            &model,
            self.m,
            tau_e,
            self.b.clone(),
            self.d_theta.clone(),
            self.d_q.clone(),
        )
    }

    /// Pack (q, θ, q̇, θ̇) into one state vector.
    pub fn pack(&self, q: &[f64], th: &[f64], dq: &[f64], dth: &[f64]) -> Vec<f64> {
        assert_eq!(q.len(), self.n);
        assert_eq!(th.len(), self.m * self.n);
        let mut x = q.to_vec();
        x.extend_from_slice(th);
        x.extend_from_slice(dq);
        x.extend_from_slice(dth);
        x
    }

    pub fn split<'x>(&self, x: &'x [f64]) -> (&'x [f64], &'x [f64], &'x [f64], &'x [f64]) {
        let (n, mn) = (self.n, self.m * self.n);
        (
            &x[..n],
            &x[n..n + mn],
            &x[n + mn..2 * n + mn],
            &x[2 * n + mn..],
        )
    }

    /// Link acceleration from the link equation.
    pub fn qdd(&self, x: &[f64]) -> Vec<f64> {
        let (q, th, dq, _) = self.split(x);
        let tau: Vec<f64> = (0..self.n)
            .map(|j| {
                let mut t = -self.d_q[j] * dq[j];
                for i in 0..self.m {
                    t -= (self.tau_e)(i, j, q[j] - th[i * self.n + j]);
                }
                t
            })
            .collect();
        let mut data = self.data.borrow_mut();
        forward_dynamics(&self.model, &mut data, q, dq, &tau)
            .unwrap()
            .as_slice()
            .to_vec()
    }

    /// Motor accelerations for the input τ (m·n).
    pub fn thdd(&self, x: &[f64], tau: &[f64]) -> Vec<f64> {
        let (q, th, _, dth) = self.split(x);
        (0..self.m * self.n)
            .map(|k| {
                let j = k % self.n;
                let i = k / self.n;
                (tau[k] + (self.tau_e)(i, j, q[j] - th[k]) - self.d_theta[k] * dth[k]) / self.b[k]
            })
            .collect()
    }

    /// ẋ = f(x, τ).
    pub fn f(&self, x: &[f64], tau: &[f64]) -> Vec<f64> {
        let (_, _, dq, dth) = self.split(x);
        let mut out = dq.to_vec();
        out.extend_from_slice(dth);
        out.extend(self.qdd(x));
        out.extend(self.thdd(x, tau));
        out
    }

    /// (q̈, q⁽³⁾, q⁽⁴⁾) under the constant input τ, by nested finite differences with time
    /// step `h`.
    pub fn link_derivatives(&self, x: &[f64], tau: &[f64], h: f64) -> [Vec<f64>; 3] {
        let f = |x: &[f64]| self.f(x, tau);
        let a = |x: &[f64]| self.qdd(x);
        let j = |x: &[f64]| lie(&a, &f, x, h);
        let s = lie(&j, &f, x, h);
        [a(x), j(x), s]
    }

    /// (y, ẏ, ÿ) of an output y(x) under the constant input τ.
    pub fn output_derivatives(
        &self,
        y: &dyn Fn(&[f64]) -> Vec<f64>,
        x: &[f64],
        tau: &[f64],
        h: f64,
    ) -> [Vec<f64>; 3] {
        let f = |x: &[f64]| self.f(x, tau);
        let d1 = |x: &[f64]| lie(y, &f, x, h);
        let d2 = lie(&d1, &f, x, h);
        [y(x), d1(x), d2]
    }
}

/// D y(x)[f(x)] by the 4th-order central stencil along the straight line x + s f(x).
pub fn lie(
    y: &dyn Fn(&[f64]) -> Vec<f64>,
    f: &dyn Fn(&[f64]) -> Vec<f64>,
    x: &[f64],
    h: f64,
) -> Vec<f64> {
    let d = f(x);
    let at = |s: f64| {
        let p: Vec<f64> = x.iter().zip(&d).map(|(a, b)| a + s * b).collect();
        y(&p)
    };
    let (p1, m1, p2, m2) = (at(h), at(-h), at(2.0 * h), at(-2.0 * h));
    (0..p1.len())
        .map(|k| (8.0 * (p1[k] - m1[k]) - (p2[k] - m2[k])) / (12.0 * h))
        .collect()
}

/// max_k |a_k − b_k|.
pub fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// max_k |a_k|.
pub fn max_abs(a: &[f64]) -> f64 {
    a.iter().map(|x| x.abs()).fold(0.0, f64::max)
}

/// A step for the nested differences: `frac` / ω_max with ω_max² ≈ σ_max (1/B_min + 1/λ_min(M)).
pub fn fd_step(model: &Model, q: &[f64], sigma_max: f64, b_min: f64, frac: f64) -> f64 {
    let mut data = Data::new(model);
    let m = flex_dyn::crba(model, &mut data, q).unwrap().clone();
    let lmin = m.symmetric_eigenvalues().min();
    let w2 = sigma_max * (1.0 / b_min + 1.0 / lmin);
    frac / w2.sqrt()
}

/// Solve the static pre-charge balance τ_e(p + d) + τ_e(d − p) = −g for d by bisection (test
/// set-up helper for antagonistic states).
pub fn balance_shift(t: &dyn Transmission, p: f64, g: f64) -> f64 {
    let (lo_dom, hi_dom) = t.domain();
    let lim = (hi_dom - p).min(p - lo_dom).min(f64::MAX);
    let (mut lo, mut hi) = (-lim.min(10.0) * 0.999_999, lim.min(10.0) * 0.999_999);
    let h = |d: f64| t.torque(p + d).unwrap() + t.torque(d - p).unwrap() + g;
    assert!(h(lo) < 0.0 && h(hi) > 0.0, "cannot balance g = {g}");
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if h(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A small deterministic generator.
pub struct Rng(u64);
impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.range(lo, hi)).collect()
    }
}
