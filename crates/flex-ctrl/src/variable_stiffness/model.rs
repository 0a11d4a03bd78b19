//! The variable-stiffness model of the 002 slides ("Dynamic Model of Robots with Variable
//! Joint Stiffness", "Second-Order Stiffness Model"): the measured extended state
//! [`VsState`], the reference [`VsReference`] and the stiffness dynamics
//! ([`StiffnessDynamics`]: k = τ_k with the dynamic extension, or k̈ = β + γτ_k).

use alloc::format;
use alloc::vec;
use alloc::vec::Vec;

use nalgebra::DVector;

use super::devices::DeviceFunctions;
use super::{at, atv, check_positive, put};
use crate::check::{check_input, check_output, getters, split_blocks};
use crate::elastic::Reference;
use crate::error::{CtrlError, Result};
use crate::jet::Jet;

/// The measured extended state x_e = (q, q̇, θ, θ̇, k, k̇) ∈ ℝ⁶ⁿ of a robot with variable
/// joint stiffness (002 slides, "Dynamic Model of Robots with Variable Joint Stiffness":
/// x_e = [qᵀ q̇ᵀ θᵀ θ̇ᵀ kᵀ k̇ᵀ]ᵀ), each slice of size n. For stiffness model 1 (k = τ_k with
/// the dynamic extension τ̈_k = u_k), `k` = τ_k and `dk` = τ̇_k are the extension's states.
#[derive(Debug, Clone, Copy)]
pub struct VsState<'a> {
    /// Link positions q.
    pub q: &'a [f64],
    /// Link velocities q̇.
    pub dq: &'a [f64],
    /// Motor positions θ.
    pub theta: &'a [f64],
    /// Motor velocities θ̇.
    pub dtheta: &'a [f64],
    /// Joint stiffnesses k (K = diag(k)).
    pub k: &'a [f64],
    /// Stiffness rates k̇.
    pub dk: &'a [f64],
}

impl<'a> VsState<'a> {
    /// Views the flat state of the simulator's variable-stiffness plant,
    /// x = (q, θ, q̇, θ̇, k, k̇) (6n entries, in that order), without copying.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] unless `x.len() == 6n`.
    pub fn from_flat(x: &'a [f64], n: usize) -> Result<Self> {
        let [q, theta, dq, dtheta, k, dk] = split_blocks(
            "flat variable-stiffness state (q, theta, dq, dtheta, k, dk)",
            x,
            [n; 6],
        )?;
        Ok(Self {
            q,
            dq,
            theta,
            dtheta,
            k,
            dk,
        })
    }
}

impl VsState<'_> {
    /// Check sizes and finiteness of the six vectors.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::NonFinite`].
    pub fn check(&self, n: usize) -> Result<()> {
        check_input("q", self.q, n)?;
        check_input("dq", self.dq, n)?;
        check_input("theta", self.theta, n)?;
        check_input("dtheta", self.dtheta, n)?;
        check_input("k", self.k, n)?;
        check_input("dk", self.dk, n)
    }

    /// The state of joint `i` (zeros past the end).
    #[must_use]
    pub fn joint(&self, i: usize) -> JointSample {
        JointSample {
            q: at(self.q, i),
            dq: at(self.dq, i),
            theta: at(self.theta, i),
            dtheta: at(self.dtheta, i),
            k: at(self.k, i),
            dk: at(self.dk, i),
        }
    }
}

/// The state of one joint, (qᵢ, q̇ᵢ, θᵢ, θ̇ᵢ, kᵢ, k̇ᵢ), handed to a [`StiffnessDynamics`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointSample {
    /// qᵢ.
    pub q: f64,
    /// q̇ᵢ.
    pub dq: f64,
    /// θᵢ.
    pub theta: f64,
    /// θ̇ᵢ.
    pub dtheta: f64,
    /// kᵢ.
    pub k: f64,
    /// k̇ᵢ.
    pub dk: f64,
}

/// A reference sample for (q_d, k_d) (002 slides, "Dynamic Inversion": q_d ∈ C⁴,
/// k_d ∈ C²): q_d … q_d⁽⁴⁾ and k_d, k̇_d, k̈_d, each of size n.
#[derive(Debug, Clone, Copy)]
pub struct VsReference<'a> {
    /// q_d and its first four derivatives.
    pub link: Reference<'a>,
    /// k_d.
    pub k: &'a [f64],
    /// k̇_d.
    pub dk: &'a [f64],
    /// k̈_d.
    pub ddk: &'a [f64],
}

impl VsReference<'_> {
    /// Check sizes and finiteness.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::NonFinite`].
    pub fn check(&self, n: usize) -> Result<()> {
        self.link.check(n)?;
        check_input("k_d", self.k, n)?;
        check_input("dk_d", self.dk, n)?;
        check_input("ddk_d", self.ddk, n)
    }
}

// ---------------------------------------------------------------------------------------
// Stiffness models
// ---------------------------------------------------------------------------------------

/// The stiffness dynamics k̈ᵢ = βᵢ(x) + γᵢ(x)·(stiffness input)ᵢ per joint (002 slides,
/// "Second-Order Stiffness Model": k̈ = β(q, θ) + γ(q, θ)τ_k; the slides' β(q, θ) is
/// generalised to the whole joint state, see the module docs).
///
/// For model 1 (k = τ_k, slides item 1) after the dynamic extension τ̈_k = u_k
/// ("Dynamic Feedback Linearization") the stiffness input is u_k and (β, γ) = (0, 1):
/// that is [`DirectStiffness`].
pub trait StiffnessDynamics {
    /// `true` for model 1 (k = τ_k, input u_k = τ̈_k of the dynamic extension); `false`
    /// (the default) for model 2 (input τ_k).
    fn dynamic_extension(&self) -> bool {
        false
    }

    /// (βᵢ, γᵢ) of joint `joint` at its state `x`. Must be finite; γᵢ = 0 makes the
    /// decoupling matrix singular.
    ///
    /// # Errors
    /// Any [`CtrlError`] (the controller forwards it).
    fn coefficients(&self, joint: usize, x: &JointSample) -> Result<(f64, f64)>;
}

/// Stiffness model 1 of the 002 slides: k = τ_k, with the dynamic extension τ̈_k = u_k
/// ("Dynamic Feedback Linearization": the decoupling matrix of k = τ_k is structurally
/// singular). The controller's stiffness input is u_k; (β, γ) = (0, 1), so
/// Q = [[M⁻¹KB⁻¹, −M⁻¹Φ], [0, I]] ("Feedback Linearized Model", model 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DirectStiffness;

impl StiffnessDynamics for DirectStiffness {
    fn dynamic_extension(&self) -> bool {
        true
    }

    fn coefficients(&self, _joint: usize, _x: &JointSample) -> Result<(f64, f64)> {
        Ok((0.0, 1.0))
    }
}

/// The default stiffness model 2 (002 slides, "Second-Order Stiffness Model") with
/// β = 0 and γᵢ constant: k̈ᵢ = γᵢ τ_k,i (a stiffness actuator that is a pure double
/// integrator of τ_k scaled by γᵢ, e.g. γᵢ = 1/B_s,i for an inertia B_s,i).
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantGain {
    gamma: DVector<f64>,
}

impl ConstantGain {
    /// γᵢ per joint (finite, nonzero).
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] for a zero or non-finite γᵢ.
    pub fn new(gamma: &[f64]) -> Result<Self> {
        for (i, g) in gamma.iter().enumerate() {
            if !g.is_finite() || *g == 0.0 {
                return Err(CtrlError::InvalidParameter {
                    what: format!("gamma[{i}]"),
                    value: *g,
                    reason: "must be finite and nonzero (else Q is singular)",
                });
            }
        }
        Ok(Self {
            gamma: DVector::from_column_slice(gamma),
        })
    }

    /// The same γ on each of `n` joints.
    ///
    /// # Errors
    /// As [`ConstantGain::new`].
    pub fn uniform(n: usize, gamma: f64) -> Result<Self> {
        Self::new(&vec![gamma; n])
    }

    /// γ.
    #[must_use]
    pub fn gamma(&self) -> &DVector<f64> {
        &self.gamma
    }
}

impl StiffnessDynamics for ConstantGain {
    fn coefficients(&self, joint: usize, _x: &JointSample) -> Result<(f64, f64)> {
        let g = self
            .gamma
            .get(joint)
            .copied()
            .ok_or(CtrlError::DimensionMismatch {
                what: "gamma",
                expected: joint + 1,
                got: self.gamma.len(),
            })?;
        Ok((0.0, g))
    }
}

/// A stiffness model 2 (002 slides, "Second-Order Stiffness Model") from a closure
/// `|joint, x| -> (β, γ)` (it must not allocate if the controller is to stay
/// allocation-free).
#[derive(Clone, Copy)]
pub struct StiffnessFn<F>(pub F);

impl<F> core::fmt::Debug for StiffnessFn<F> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("StiffnessFn")
    }
}

impl<F: Fn(usize, &JointSample) -> (f64, f64)> StiffnessDynamics for StiffnessFn<F> {
    fn coefficients(&self, joint: usize, x: &JointSample) -> Result<(f64, f64)> {
        Ok((self.0)(joint, x))
    }
}

/// An antagonistic device with **linear** generalized displacement g(δ) = c δ (Migliore
/// quadratic, VSA cubic polynomial: c = 1) seen as stiffness model 2 of the K(q − θ) model
/// (002 slides, "Application to Antagonistic Variable Stiffness Devices" → "Second-Order
/// Stiffness Model"): θ = p, motor inertia 2B, k = c f(s), k̇ = c f′(s)ṡ,
/// k̈ = β + γτ_k with β = c(f″(s)ṡ² − f′(s) h(q − p, s)/B), γ = c f′(s)/B (B s̈ + h = τ_k).
///
/// β depends on the stiffness-actuator state (s, ṡ), which is not part of x_e: call
/// [`LinearDeviceStiffness::set_actuator_state`] before each `compute` (or use
/// [`VariableStiffnessFl::compute_ps`](super::VariableStiffnessFl::compute_ps), which does it). Devices with nonlinear g (Palli)
/// are rejected: use [`AntagonisticFl`](super::AntagonisticFl).
#[derive(Debug, Clone)]
pub struct LinearDeviceStiffness<D> {
    devices: Vec<D>,
    b: DVector<f64>,
    c: DVector<f64>,
    s: DVector<f64>,
    ds: DVector<f64>,
    pub(super) k: DVector<f64>,
    pub(super) dk: DVector<f64>,
}

impl<D: DeviceFunctions> LinearDeviceStiffness<D> {
    /// One device per joint and the inertia B of each of its two motors (> 0). Checks that
    /// g is linear, g(δ) = c δ with c > 0 (g(0) = 0, g″ = g‴ = 0 and g′ constant at sample
    /// points δ ∈ [−1, 1]).
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`]; [`CtrlError::InvalidParameter`] for B ≤ 0 or a
    /// nonlinear g.
    pub fn new(devices: Vec<D>, motor_inertia: &[f64]) -> Result<Self> {
        let n = devices.len();
        check_positive("B", motor_inertia, n)?;
        let mut c = DVector::zeros(n);
        for (i, d) in devices.iter().enumerate() {
            let c0 = d.g(Jet::variable(0.0)).d1;
            let linear = [-1.0, -0.4, 0.0, 0.3, 1.0].iter().all(|&x| {
                let j = d.g(Jet::variable(x));
                let tol = 1e-12 * (1.0 + c0.abs());
                (j.v - c0 * x).abs() <= tol
                    && (j.d1 - c0).abs() <= tol
                    && j.d2.abs() <= tol
                    && j.d3.abs() <= tol
            });
            if !(linear && c0.is_finite() && c0 > 0.0) {
                return Err(CtrlError::InvalidParameter {
                    what: format!("g of the {} device of joint {i}", D::NAME),
                    value: c0,
                    reason: "must be linear, g(δ) = c δ with c > 0, for the K(q − θ) model \
                             (use AntagonisticFl for a nonlinear g)",
                });
            }
            put(&mut c, i, c0);
        }
        Ok(Self {
            devices,
            b: DVector::from_column_slice(motor_inertia),
            c,
            s: DVector::zeros(n),
            ds: DVector::zeros(n),
            k: DVector::zeros(n),
            dk: DVector::zeros(n),
        })
    }

    /// Number of joints.
    #[must_use]
    pub fn nv(&self) -> usize {
        self.devices.len()
    }

    /// Store the stiffness-actuator state (s, ṡ) of every joint and compute k = c f(s),
    /// k̇ = c f′(s)ṡ. Allocation-free.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::NonFinite`].
    pub fn set_actuator_state(&mut self, s: &[f64], ds: &[f64]) -> Result<()> {
        let n = self.nv();
        check_input("s", s, n)?;
        check_input("ds", ds, n)?;
        for (i, d) in self.devices.iter().enumerate() {
            let f = d.f(Jet::variable(at(s, i)));
            let c = atv(&self.c, i);
            put(&mut self.s, i, at(s, i));
            put(&mut self.ds, i, at(ds, i));
            put(&mut self.k, i, c * f.v);
            put(&mut self.dk, i, c * f.d1 * at(ds, i));
        }
        check_output("device stiffness k", &self.k)?;
        check_output("device stiffness rate", &self.dk)
    }

    getters! {
        /// k = c f(s) of the last [`Self::set_actuator_state`].
        #[must_use] pub fn stiffness -> DVector<f64> = k;
        /// k̇ = c f′(s)ṡ of the last [`Self::set_actuator_state`].
        #[must_use] pub fn stiffness_rate -> DVector<f64> = dk;
        /// The motor inertia B of each of the two motors of a joint.
        #[must_use] pub fn motor_inertia -> DVector<f64> = b;
    }
}

impl<D: DeviceFunctions> StiffnessDynamics for LinearDeviceStiffness<D> {
    fn coefficients(&self, joint: usize, x: &JointSample) -> Result<(f64, f64)> {
        let d = self
            .devices
            .get(joint)
            .ok_or(CtrlError::DimensionMismatch {
                what: "devices",
                expected: joint + 1,
                got: self.devices.len(),
            })?;
        let (s, ds, b, c) = (
            atv(&self.s, joint),
            atv(&self.ds, joint),
            atv(&self.b, joint),
            atv(&self.c, joint),
        );
        let f = d.f(Jet::variable(s));
        let h = d.h(x.q - x.theta, s);
        let beta = c * (f.d2 * ds * ds - f.d1 * h / b);
        let gamma = c * f.d1 / b;
        Ok((beta, gamma))
    }
}
