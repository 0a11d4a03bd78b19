//! Joints with antagonistic actuation: two (or m) motors per joint acting on the link
//! through their own transmissions (Sects. 5–6 of 000_daacad520e10b47d.txt).
//!
//! | module | what | seed |
//! | --- | --- | --- |
//! | [`solver`] | the target deformations (φ₁₀, φ₂₀) of system (40) by warm-started Newton ([`AntagonisticNewton`], [`solve_antagonistic`]); their rates after (43) ([`antagonistic_rates`]) | (40), (43), Fig. 6 |
//! | [`vsa`] | [`VsaCancellation`]: variable-stiffness joints, cancellation law (39) | (31–43) |
//! | [`constant`] | [`AntagonisticConstantCancellation`]: constant but different stiffness, (54–55), m motors (56) | (44–56) |
//!
//! # State layout (DESIGN §6)
//!
//! [`AntagonisticState`]: q, q̇ have n entries (one per joint); θ, θ̇ have m·n entries,
//! **all first motors, then all second motors** (…): motor i of joint j is entry i·n + j.
//! The inputs τ₀ and the output torques use the same layout. For the VSA law m = 2.

pub mod constant;
pub mod solver;
pub mod vsa;

pub use constant::{AntagonisticConstantCancellation, ConstantAntagonisticDrives};
pub use solver::{
    AntagonisticNewton, AntagonisticSolution, MATRIX_A, Mat2, NewtonOptions, antagonistic_matrix,
    antagonistic_rates, antagonistic_rates_at, antagonistic_residual, solve_antagonistic,
    solve_antagonistic_with, solve_mat2,
};
pub use vsa::VsaCancellation;

use crate::check::{check_input, split_blocks};
#[cfg(doc)]
use crate::error::CtrlError;
use crate::error::Result;

/// The measured state of n antagonistic joints with m motors each (Sects. 5–6 of
/// 000_daacad520e10b47d.txt): link q, q̇ (n each), motors θ, θ̇ (m·n each, all first motors,
/// then all second motors, …; motor i of joint j at i·n + j).
#[derive(Debug, Clone, Copy)]
pub struct AntagonisticState<'a> {
    /// Link positions q (n).
    pub q: &'a [f64],
    /// Motor positions θ (m·n, motor-major).
    pub theta: &'a [f64],
    /// Link velocities q̇ (n).
    pub dq: &'a [f64],
    /// Motor velocities θ̇ (m·n, motor-major).
    pub dtheta: &'a [f64],
}

impl<'a> AntagonisticState<'a> {
    /// Views a flat state x = (q, θ, q̇, θ̇) of `n` joints with `m` motors each
    /// ((2 + 2m)·n entries: q (n), θ (m·n, motor-major), q̇ (n), θ̇ (m·n)) without copying;
    /// the layout of the simulator's antagonistic plant.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] unless `x.len() == (2 + 2m)·n`.
    pub fn from_flat(x: &'a [f64], n: usize, m: usize) -> Result<Self> {
        let [q, theta, dq, dtheta] = split_blocks(
            "flat antagonistic state (q, theta, dq, dtheta)",
            x,
            [n, m * n, n, m * n],
        )?;
        Ok(Self {
            q,
            theta,
            dq,
            dtheta,
        })
    }
}

impl AntagonisticState<'_> {
    /// Check sizes (n joints, m motors per joint) and finiteness.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] or [`CtrlError::NonFinite`].
    pub fn check(&self, n: usize, m: usize) -> Result<()> {
        check_input("q", self.q, n)?;
        check_input("theta", self.theta, m * n)?;
        check_input("dq", self.dq, n)?;
        check_input("dtheta", self.dtheta, m * n)
    }
}
