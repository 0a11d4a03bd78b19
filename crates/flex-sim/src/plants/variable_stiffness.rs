//! Plants: state-derivative functions of the papers' models on flex-dyn (DESIGN §5).
//!
//! - [`ElasticPlant`]: elastic joints (1–2) of 000_daacad520e10b47d.txt, state (q, θ, q̇, θ̇);
//! - [`NonlinearPlant`]: nonlinear flexible joints (22–23), n joints, state (q, θ, q̇, θ̇);
//! - [`AntagonisticPlant`]: two motors per joint (31–33) and (44–46), state
//!   (q, θ₁, θ₂, q̇, θ̇₁, θ̇₂) with all first motors then all second motors (DESIGN §6).
//!
//! Link dynamics come from flex-dyn's forward dynamics q̈ = M⁻¹(τ_link − c − g); the gravity-free
//! twin is the same plant built on a model with zero gravity ([`without_gravity`]).

use std::sync::Arc;

use flex_ctrl::{ElasticDrives, Transmission};
use flex_dyn::{Data, Model, forward_dynamics};

use crate::error::{Result, SimError, check_len};
use crate::rk4::Plant;
use crate::sink::{SampleDims, SampleMut};

/// A shared, thread-safe transmission characteristic.
pub type SharedTransmission = Arc<dyn Transmission + Send + Sync>;

/// The same model with gravity switched off (for the gravity-free twin of DESIGN §5).
pub fn without_gravity(model: &Model) -> Result<Model> {
    Ok(model.clone().with_gravity([0.0, 0.0, 0.0])?)
}

fn part<'a>(x: &'a [f64], k: usize, n: usize, what: &'static str) -> Result<&'a [f64]> {
    x.get(k * n..(k + 1) * n)
        .ok_or(SimError::DimensionMismatch {
            what,
            expected: (k + 1) * n,
            got: x.len(),
        })
}

fn part_mut<'a>(x: &'a mut [f64], k: usize, n: usize, what: &'static str) -> Result<&'a mut [f64]> {
    let len = x.len();
    x.get_mut(k * n..(k + 1) * n)
        .ok_or(SimError::DimensionMismatch {
            what,
            expected: (k + 1) * n,
            got: len,
        })
}

fn copy(dst: &mut [f64], src: &[f64]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s;
    }
}

/// Elastic joints of constant stiffness, eqs. (1–2) of 000_daacad520e10b47d.txt:
/// M(q)q̈ + c + g + D_q q̇ + K(q − θ) = 0, B θ̈ + D_θ θ̇ + K(θ − q) = τ.
/// State x = (q, θ, q̇, θ̇) (4n), input τ (n).
#[derive(Debug, Clone)]
pub struct ElasticPlant {
    model: Model,
    drives: ElasticDrives,
    data: Data,
    link_torque: Vec<f64>,
}

impl ElasticPlant {
    /// The plant of `model` (with its gravity) and `drives`.
    pub fn new(model: &Model, drives: &ElasticDrives) -> Result<Self> {
        drives.check_model(model)?;
        Ok(Self {
            model: model.clone(),
            drives: drives.clone(),
            data: Data::new(model),
            link_torque: vec![0.0; model.nv()],
        })
    }

    /// Number of joints.
    pub fn nv(&self) -> usize {
        self.model.nv()
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }
}

impl Plant for ElasticPlant {
    fn state_dim(&self) -> usize {
        4 * self.nv()
    }

    fn input_dim(&self) -> usize {
        self.nv()
    }

    fn derivative(&mut self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<()> {
        let n = self.nv();
        let (q, th, dq, dth) = (
            part(x, 0, n, "x")?,
            part(x, 1, n, "x")?,
            part(x, 2, n, "x")?,
            part(x, 3, n, "x")?,
        );
        let d = &self.drives;
        for (i, lt) in self.link_torque.iter_mut().enumerate() {
            let g = |v: &[f64]| v.get(i).copied().unwrap_or(0.0);
            let k = d.stiffness().get(i).copied().unwrap_or(0.0);
            let dqd = d.link_damping().get(i).copied().unwrap_or(0.0);
            *lt = k * (g(th) - g(q)) - dqd * g(dq);
        }
        let qdd = forward_dynamics(&self.model, &mut self.data, q, dq, &self.link_torque)?;
        copy(part_mut(dx, 0, n, "dx")?, dq);
        copy(part_mut(dx, 1, n, "dx")?, dth);
        copy(part_mut(dx, 2, n, "dx")?, qdd.as_slice());
        let thdd = part_mut(dx, 3, n, "dx")?;
        for (i, a) in thdd.iter_mut().enumerate() {
            let g = |v: &[f64]| v.get(i).copied().unwrap_or(0.0);
            let b = d.motor_inertia().get(i).copied().unwrap_or(1.0);
            let k = d.stiffness().get(i).copied().unwrap_or(0.0);
            let dt = d.motor_damping().get(i).copied().unwrap_or(0.0);
            *a = (g(u) - dt * g(dth) - k * (g(th) - g(q))) / b;
        }
        Ok(())
    }

    fn sample_dims(&self) -> SampleDims {
        SampleDims::elastic(self.nv())
    }

    fn observe(&mut self, _t: f64, x: &[f64], u: &[f64], out: SampleMut<'_>) -> Result<()> {
        let n = self.nv();
        copy(out.q, part(x, 0, n, "x")?);
        copy(out.theta, part(x, 1, n, "x")?);
        copy(out.dq, part(x, 2, n, "x")?);
        copy(out.dtheta, part(x, 3, n, "x")?);
        copy(out.tau, u);
        copy(out.stiffness, self.drives.stiffness().as_slice());
        Ok(())
    }
}

/// Motor-side parameters of single-motor nonlinear joints: inertia B and damping D_θ (per
/// joint), link damping D_q.
#[derive(Debug, Clone, PartialEq)]
pub struct MotorParams {
    /// Motor inertias B (> 0).
    pub b: Vec<f64>,
    /// Motor viscous damping D_θ (≥ 0).
    pub d_theta: Vec<f64>,
    /// Link viscous damping D_q (≥ 0).
    pub d_q: Vec<f64>,
}

/// Nonlinear flexible joints, eqs. (22–23) of 000_daacad520e10b47d.txt, n joints:
/// M(q)q̈ + c + g + D_q q̇ + τ_e(φ) = 0, B θ̈ + D_θ θ̇ − τ_e(φ) = τ, φ = q − θ.
/// State x = (q, θ, q̇, θ̇) (4n), input τ (n); logged stiffness σ(φ).
#[derive(Clone)]
pub struct NonlinearPlant {
    model: Model,
    transmissions: Vec<SharedTransmission>,
    motors: MotorParams,
    data: Data,
    link_torque: Vec<f64>,
    tau_e: Vec<f64>,
}

impl std::fmt::Debug for NonlinearPlant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NonlinearPlant")
            .field("model", &self.model.name())
            .field("transmissions", &self.transmissions.len())
            .finish()
    }
}

impl NonlinearPlant {
    /// The plant of `model`, one transmission per joint.
    pub fn new(
        model: &Model,
        transmissions: Vec<SharedTransmission>,
        motors: MotorParams,
    ) -> Result<Self> {
        let n = model.nv();
        check_len("transmissions", n, transmissions.len())?;
        check_len("B", n, motors.b.len())?;
        check_len("D_theta", n, motors.d_theta.len())?;
        check_len("D_q", n, motors.d_q.len())?;
        Ok(Self {
            model: model.clone(),
            transmissions,
            motors,
            data: Data::new(model),
            link_torque: vec![0.0; n],
            tau_e: vec![0.0; n],
        })
    }

    fn nv(&self) -> usize {
        self.model.nv()
    }
}

impl Plant for NonlinearPlant {
    fn state_dim(&self) -> usize {
        4 * self.nv()
    }

    fn input_dim(&self) -> usize {
        self.nv()
    }

    fn derivative(&mut self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<()> {
        let n = self.nv();
        let (q, th, dq, dth) = (
            part(x, 0, n, "x")?,
            part(x, 1, n, "x")?,
            part(x, 2, n, "x")?,
            part(x, 3, n, "x")?,
        );
        for (i, ((lt, te), tr)) in self
            .link_torque
            .iter_mut()
            .zip(self.tau_e.iter_mut())
            .zip(&self.transmissions)
            .enumerate()
        {
            let g = |v: &[f64]| v.get(i).copied().unwrap_or(0.0);
            *te = tr.torque(g(q) - g(th))?;
            *lt = -*te - self.motors.d_q.get(i).copied().unwrap_or(0.0) * g(dq);
        }
        let qdd = forward_dynamics(&self.model, &mut self.data, q, dq, &self.link_torque)?;
        copy(part_mut(dx, 0, n, "dx")?, dq);
        copy(part_mut(dx, 1, n, "dx")?, dth);
        copy(part_mut(dx, 2, n, "dx")?, qdd.as_slice());
        for (i, a) in part_mut(dx, 3, n, "dx")?.iter_mut().enumerate() {
            let g = |v: &[f64]| v.get(i).copied().unwrap_or(0.0);
            *a = (g(u) + g(&self.tau_e) - g(&self.motors.d_theta) * g(dth)) / g(&self.motors.b);
        }
        Ok(())
    }

    fn sample_dims(&self) -> SampleDims {
        SampleDims::elastic(self.nv())
    }

    fn observe(&mut self, _t: f64, x: &[f64], u: &[f64], out: SampleMut<'_>) -> Result<()> {
        let n = self.nv();
        let (q, th) = (part(x, 0, n, "x")?, part(x, 1, n, "x")?);
        copy(out.q, q);
        copy(out.theta, th);
        copy(out.dq, part(x, 2, n, "x")?);
        copy(out.dtheta, part(x, 3, n, "x")?);
        copy(out.tau, u);
        for (i, (s, tr)) in out
            .stiffness
            .iter_mut()
            .zip(&self.transmissions)
            .enumerate()
        {
            let g = |v: &[f64]| v.get(i).copied().unwrap_or(0.0);
            *s = tr.stiffness(g(q) - g(th))?;
        }
        Ok(())
    }
}

/// Parameters of the two motors of each antagonistic joint (per joint; index 0 = first
/// motor, 1 = second motor).
#[derive(Debug, Clone, PartialEq)]
pub struct AntagonisticMotors {
    /// Motor inertias (B₁, B₂) per joint (> 0).
    pub b: [Vec<f64>; 2],
    /// Motor damping (D_θ1, D_θ2) per joint (≥ 0).
    pub d_theta: [Vec<f64>; 2],
    /// Link damping D_q per joint (≥ 0).
    pub d_q: Vec<f64>,
}

/// Antagonistic joints, two motors each, eqs. (31–33) (and (44–46) with linear
/// transmissions K₁, K₂) of 000_daacad520e10b47d.txt, n joints:
/// M(q)q̈ + c + g + D_q q̇ + τ_e1(φ₁) + τ_e2(φ₂) = 0, Bᵢθ̈ᵢ + D_θiθ̇ᵢ − τ_ei(φᵢ) = τᵢ,
/// φᵢ = q − θᵢ. State x = (q, θ₁, θ₂, q̇, θ̇₁, θ̇₂) (6n), input (τ₁, τ₂) (2n); logged θ, τ and
/// stiffness σ(φᵢ) list all first motors then all second motors (DESIGN §6).
#[derive(Clone)]
pub struct AntagonisticPlant {
    model: Model,
    transmissions: [Vec<SharedTransmission>; 2],
    motors: AntagonisticMotors,
    data: Data,
    link_torque: Vec<f64>,
    tau_e: [Vec<f64>; 2],
}

impl std::fmt::Debug for AntagonisticPlant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AntagonisticPlant")
            .field("model", &self.model.name())
            .finish()
    }
}

impl AntagonisticPlant {
    /// The plant of `model`, with `transmissions[m][j]` the transmission of motor m of joint j.
    pub fn new(
        model: &Model,
        transmissions: [Vec<SharedTransmission>; 2],
        motors: AntagonisticMotors,
    ) -> Result<Self> {
        let n = model.nv();
        for m in 0..2 {
            let (tr, b, d) = match m {
                0 => (&transmissions[0], &motors.b[0], &motors.d_theta[0]),
                _ => (&transmissions[1], &motors.b[1], &motors.d_theta[1]),
            };
            check_len("transmissions", n, tr.len())?;
            check_len("B", n, b.len())?;
            check_len("D_theta", n, d.len())?;
        }
        check_len("D_q", n, motors.d_q.len())?;
        Ok(Self {
            model: model.clone(),
            transmissions,
            motors,
            data: Data::new(model),
            link_torque: vec![0.0; n],
            tau_e: [vec![0.0; n], vec![0.0; n]],
        })
    }

    fn nv(&self) -> usize {
        self.model.nv()
    }
}

impl Plant for AntagonisticPlant {
    fn state_dim(&self) -> usize {
        6 * self.nv()
    }

    fn input_dim(&self) -> usize {
        2 * self.nv()
    }

    fn derivative(&mut self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<()> {
        let n = self.nv();
        let q = part(x, 0, n, "x")?;
        let th = [part(x, 1, n, "x")?, part(x, 2, n, "x")?];
        let dq = part(x, 3, n, "x")?;
        let dth = [part(x, 4, n, "x")?, part(x, 5, n, "x")?];
        let [te1, te2] = &mut self.tau_e;
        let [tr1, tr2] = &self.transmissions;
        for (i, lt) in self.link_torque.iter_mut().enumerate() {
            let g = |v: &[f64]| v.get(i).copied().unwrap_or(0.0);
            let (Some(t1), Some(t2), Some(e1), Some(e2)) =
                (tr1.get(i), tr2.get(i), te1.get_mut(i), te2.get_mut(i))
            else {
                continue;
            };
            *e1 = t1.torque(g(q) - g(th[0]))?;
            *e2 = t2.torque(g(q) - g(th[1]))?;
            *lt = -*e1 - *e2 - g(&self.motors.d_q) * g(dq);
        }
        let qdd = forward_dynamics(&self.model, &mut self.data, q, dq, &self.link_torque)?;
        copy(part_mut(dx, 0, n, "dx")?, dq);
        copy(part_mut(dx, 1, n, "dx")?, dth[0]);
        copy(part_mut(dx, 2, n, "dx")?, dth[1]);
        copy(part_mut(dx, 3, n, "dx")?, qdd.as_slice());
        for m in 0..2 {
            let um = part(u, m, n, "u")?;
            let (b, d, te, w) = if m == 0 {
                (
                    &self.motors.b[0],
                    &self.motors.d_theta[0],
                    &self.tau_e[0],
                    dth[0],
                )
            } else {
                (
                    &self.motors.b[1],
                    &self.motors.d_theta[1],
                    &self.tau_e[1],
                    dth[1],
                )
            };
            for (i, a) in part_mut(dx, 4 + m, n, "dx")?.iter_mut().enumerate() {
                let g = |v: &[f64]| v.get(i).copied().unwrap_or(0.0);
                *a = (g(um) + g(te) - g(d) * g(w)) / g(b);
            }
        }
        Ok(())
    }

    fn sample_dims(&self) -> SampleDims {
        SampleDims::antagonistic(self.nv())
    }

    fn observe(&mut self, _t: f64, x: &[f64], u: &[f64], out: SampleMut<'_>) -> Result<()> {
        let n = self.nv();
        let q = part(x, 0, n, "x")?;
        copy(out.q, q);
        copy(out.dq, part(x, 3, n, "x")?);
        copy(out.theta, x.get(n..3 * n).unwrap_or(&[]));
        copy(out.dtheta, x.get(4 * n..6 * n).unwrap_or(&[]));
        copy(out.tau, u);
        for (k, s) in out.stiffness.iter_mut().enumerate() {
            let (m, i) = (k / n.max(1), k % n.max(1));
            let tr = if m == 0 {
                self.transmissions[0].get(i)
            } else {
                self.transmissions[1].get(i)
            };
            let th = x.get((1 + m) * n + i).copied().unwrap_or(0.0);
            let qi = q.get(i).copied().unwrap_or(0.0);
            if let Some(tr) = tr {
                *s = tr.stiffness(qi - th)?;
            }
        }
        Ok(())
    }
}

/// The stiffness dynamics of a [`VariableStiffnessPlant`]: k̈ᵢ = βᵢ + γᵢ uᵢ (002 slides,
/// second-order stiffness model), evaluated with the controller's own trait so that plant
/// and law share one definition. With [`flex_ctrl::DirectStiffness`] ((β, γ) = (0, 1)) the
/// stiffness states are those of the dynamic extension τ̈_k = u_k of model 1 (k = τ_k).
pub type StiffnessModel = Box<dyn flex_ctrl::StiffnessDynamics + Send>;

/// Robots with variable joint stiffness (002 slides, "Dynamic Model of Robots with Variable
/// Joint Stiffness"): M(q)q̈ + N(q, q̇) + K(q − θ) = 0, B θ̈ + K(θ − q) = τ, K = diag(k), with
/// k̈ = β + γ u_k. State x = (q, θ, q̇, θ̇, k, k̇) (6n), input (τ, u_k) (2n); logged tau holds
/// (τ, u_k) and stiffness holds k.
pub struct VariableStiffnessPlant {
    model: Model,
    b: Vec<f64>,
    stiffness: StiffnessModel,
    data: Data,
    link_torque: Vec<f64>,
}

impl std::fmt::Debug for VariableStiffnessPlant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VariableStiffnessPlant")
            .field("model", &self.model.name())
            .field("b", &self.b)
            .finish()
    }
}

impl VariableStiffnessPlant {
    /// The plant of `model` with motor inertias `b` (> 0) and stiffness dynamics `stiffness`.
    pub fn new(model: &Model, b: &[f64], stiffness: StiffnessModel) -> Result<Self> {
        let n = model.nv();
        check_len("B", n, b.len())?;
        if b.iter().any(|x| !x.is_finite() || *x <= 0.0) {
            return Err(SimError::invalid_option(
                "B",
                "motor inertias must be finite and > 0",
            ));
        }
        Ok(Self {
            model: model.clone(),
            b: b.to_vec(),
            stiffness,
            data: Data::new(model),
            link_torque: vec![0.0; n],
        })
    }

    fn nv(&self) -> usize {
        self.model.nv()
    }
}

impl Plant for VariableStiffnessPlant {
    fn state_dim(&self) -> usize {
        6 * self.nv()
    }

    fn input_dim(&self) -> usize {
        2 * self.nv()
    }

    fn derivative(&mut self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<()> {
        let n = self.nv();
        let (q, th, dq, dth, k, dk) = (
            part(x, 0, n, "x")?,
            part(x, 1, n, "x")?,
            part(x, 2, n, "x")?,
            part(x, 3, n, "x")?,
            part(x, 4, n, "x")?,
            part(x, 5, n, "x")?,
        );
        let (tau, uk) = (part(u, 0, n, "u")?, part(u, 1, n, "u")?);
        for (i, lt) in self.link_torque.iter_mut().enumerate() {
            let g = |v: &[f64]| v.get(i).copied().unwrap_or(0.0);
            *lt = g(k) * (g(th) - g(q));
        }
        let qdd = forward_dynamics(&self.model, &mut self.data, q, dq, &self.link_torque)?;
        copy(part_mut(dx, 0, n, "dx")?, dq);
        copy(part_mut(dx, 1, n, "dx")?, dth);
        copy(part_mut(dx, 2, n, "dx")?, qdd.as_slice());
        for (i, a) in part_mut(dx, 3, n, "dx")?.iter_mut().enumerate() {
            let g = |v: &[f64]| v.get(i).copied().unwrap_or(0.0);
            *a = (g(tau) - g(k) * (g(th) - g(q))) / g(&self.b);
        }
        copy(part_mut(dx, 4, n, "dx")?, dk);
        for (i, a) in part_mut(dx, 5, n, "dx")?.iter_mut().enumerate() {
            let g = |v: &[f64]| v.get(i).copied().unwrap_or(0.0);
            let sample = flex_ctrl::JointSample {
                q: g(q),
                dq: g(dq),
                theta: g(th),
                dtheta: g(dth),
                k: g(k),
                dk: g(dk),
            };
            let (beta, gamma) = self.stiffness.coefficients(i, &sample)?;
            *a = beta + gamma * g(uk);
        }
        Ok(())
    }

    fn sample_dims(&self) -> SampleDims {
        let n = self.nv();
        SampleDims {
            q: n,
            theta: n,
            tau: 2 * n,
            stiffness: n,
        }
    }

    fn observe(&mut self, _t: f64, x: &[f64], u: &[f64], out: SampleMut<'_>) -> Result<()> {
        let n = self.nv();
        copy(out.q, part(x, 0, n, "x")?);
        copy(out.theta, part(x, 1, n, "x")?);
        copy(out.dq, part(x, 2, n, "x")?);
        copy(out.dtheta, part(x, 3, n, "x")?);
        copy(out.tau, u);
        copy(out.stiffness, part(x, 4, n, "x")?);
        Ok(())
    }
}
