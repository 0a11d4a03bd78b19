//! Forward dynamics by the articulated-body algorithm (ABA) in O(n).
//!
//! Featherstone, *Rigid Body Dynamics Algorithms* (RBDA, 2008), Table 7.1, in the joint
//! frames and with gravity entering as the root acceleration a₀ = −g (as Pinocchio's
//! `aba.hxx`):
//!
//! ```text
//! pass 1 (i = 1..n):   vᵢ = ⁱXλ vλ + Sᵢq̇ᵢ,  cᵢ = vᵢ × Sᵢq̇ᵢ,  Iᴬᵢ = Iᵢ,  pᴬᵢ = vᵢ ×* Iᵢvᵢ
//! pass 2 (i = n..1):   Uᵢ = IᴬᵢSᵢ,  Dᵢ = SᵢᵀUᵢ,  uᵢ = τᵢ − Sᵢᵀpᴬᵢ
//!                      Iᵃ = Iᴬᵢ − UᵢDᵢ⁻¹Uᵢᵀ,  pᵃ = pᴬᵢ + Iᵃcᵢ + UᵢDᵢ⁻¹uᵢ
//!                      Iᴬλ += λXᵢ* Iᵃ ⁱXλ,  pᴬλ += λXᵢ* pᵃ
//! pass 3 (i = 1..n):   a′ᵢ = ⁱXλ aλ + cᵢ,  q̈ᵢ = Dᵢ⁻¹(uᵢ − Uᵢᵀa′ᵢ),  aᵢ = a′ᵢ + Sᵢq̈ᵢ
//! ```
//!
//! The articulated inertias are kept as three 3×3 blocks ([`AbaJoint`]); the transform to
//! the parent frame is done block-wise (rotation, then the shift by the joint offset), not by
//! 6×6 products.

#[cfg(not(feature = "std"))]
use num_traits::Float;

use nalgebra::DVector;

use crate::algorithms::{internal, subspace, update_placements};
use crate::data::{Data, check_out, check_vec};
use crate::error::{DynError, Result};
use crate::model::{JointKind, Model};
use crate::spatial::{Force, Inertia, Mat3, Motion, Se3, Vec3};

/// The per-joint quantities of the articulated-body algorithm, all in joint frame `i`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct AbaJoint {
    /// Articulated-body inertia Iᴬᵢ, angular–angular block `A` (force moment n = Aω + Bv).
    pub(crate) ia_a: Mat3,
    /// Iᴬᵢ, angular–linear block `B` (n = Aω + Bv, f = Bᵀω + Cv).
    pub(crate) ia_b: Mat3,
    /// Iᴬᵢ, linear–linear block `C`.
    pub(crate) ia_c: Mat3,
    /// Articulated bias force pᴬᵢ.
    pub(crate) pa: Force,
    /// Velocity-product acceleration cᵢ = vᵢ × Sᵢq̇ᵢ.
    pub(crate) c: Motion,
    /// Uᵢ = IᴬᵢSᵢ.
    pub(crate) u: Force,
    /// 1 / Dᵢ, Dᵢ = SᵢᵀIᴬᵢSᵢ.
    pub(crate) d_inv: f64,
    /// uᵢ = τᵢ − Sᵢᵀpᴬᵢ.
    pub(crate) tau_u: f64,
}

/// Skew-symmetric matrix p̂ with p̂x = p × x.
#[inline]
fn skew(p: &Vec3) -> Mat3 {
    Mat3::new(0.0, -p.z, p.y, p.z, 0.0, -p.x, -p.y, p.x, 0.0)
}

impl AbaJoint {
    /// Set Iᴬ to the rigid-body inertia `i`: A = I_c + m(|c|²E − ccᵀ), B = m ĉ, C = m E.
    #[inline]
    fn set_inertia(&mut self, i: &Inertia) {
        self.ia_a = i.inertia_origin();
        self.ia_b = skew(&(i.com * i.mass));
        self.ia_c = Mat3::from_diagonal_element(i.mass);
    }

    /// Iᴬ m.
    #[inline]
    fn mul_motion(&self, m: &Motion) -> Force {
        Force {
            angular: self.ia_a * m.angular + self.ia_b * m.linear,
            linear: self.ia_b.tr_mul(&m.angular) + self.ia_c * m.linear,
        }
    }
}

/// Add `λXᵢ* Ia ⁱXλ` (an inertia in frame i given by its blocks) to `target` (in frame λ),
/// `x = λMᵢ`: first the rotation R(·)Rᵀ of each block, then the shift by p (the position of
/// frame i's origin in λ): B′ = B + p̂C, A′ = A − B′p̂ + p̂Bᵀ.
#[inline]
fn add_transformed(target: &mut AbaJoint, x: &Se3, a: &Mat3, b: &Mat3, c: &Mat3) {
    let r = &x.rotation;
    let rt = r.transpose();
    let a1 = r * a * rt;
    let b1 = r * b * rt;
    let c1 = r * c * rt;
    let ph = skew(&x.translation);
    let b2 = b1 + ph * c1;
    let a2 = a1 - b2 * ph + ph * b1.transpose();
    target.ia_a += a2;
    target.ia_b += b2;
    target.ia_c += c1;
}

/// Forward dynamics q̈ = M(q)⁻¹(τ − c(q, q̇) − g(q)) by the articulated-body algorithm
/// (Featherstone, RBDA Table 7.1), O(n) and without forming M.
///
/// Equal to [`crate::forward_dynamics`]'s CRBA + Cholesky result to rounding. Writes
/// `data.v`, `data.a` (body accelerations, frame i, including the root acceleration −g) and
/// `data.ddq`; does not touch `data.m`, `data.chol`, `data.tau` or `data.nle`.
///
/// # Errors
/// Size and finiteness of the inputs as the other algorithms; `Singular { what: "mass
/// matrix" }` when an articulated inertia Dᵢ = SᵢᵀIᴬᵢSᵢ is not positive (Dᵢ ≤ 1e-14 times
/// the largest D so far, M(q) then not positive definite), `NonFinite` for a non-finite result.
pub fn aba<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
) -> Result<&'d DVector<f64>> {
    data.check(model)?;
    let nv = model.nv();
    check_vec("q", q, nv)?;
    check_vec("v", v, nv)?;
    check_vec("tau", tau, nv)?;
    aba_unchecked(model, data, q, v, tau)?;
    check_out("ddq (forward_dynamics result)", data.ddq.as_slice())?;
    Ok(&data.ddq)
}

/// `Sᵀ f` and the motion subspace's action, by joint kind.
#[inline]
fn project(kind: &JointKind, f: &Force) -> f64 {
    match kind {
        JointKind::Revolute { axis } => axis.dot(&f.angular),
        JointKind::Prismatic { axis } => axis.dot(&f.linear),
    }
}

/// `U = Iᴬ S` for the joint's unit subspace.
#[inline]
fn ia_times_s(j: &AbaJoint, kind: &JointKind) -> Force {
    match kind {
        JointKind::Revolute { axis } => Force {
            angular: j.ia_a * axis,
            linear: j.ia_b.tr_mul(axis),
        },
        JointKind::Prismatic { axis } => Force {
            angular: j.ia_b * axis,
            linear: j.ia_c * axis,
        },
    }
}

pub(crate) fn aba_unchecked(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
) -> Result<()> {
    update_placements(model, data, q);
    let nj = model.njoints();
    // Pass 1: velocities, velocity-product accelerations, rigid inertias and bias forces.
    if let Some(v0) = data.v.first_mut() {
        *v0 = Motion::ZERO;
    }
    for i in 1..nj {
        let (vh, vt) = data.v.split_at_mut(i);
        let parent = *model.parents.get(i).ok_or_else(internal)?;
        let vp = vh.get(parent).ok_or_else(internal)?;
        let vi_out = vt.first_mut().ok_or_else(internal)?;
        let kind = model.kinds.get(i).ok_or_else(internal)?;
        let x = data.li_m_i.get(i).ok_or_else(internal)?;
        let inertia = model.inertias.get(i).ok_or_else(internal)?;
        let qd = *v.get(i - 1).ok_or_else(internal)?;
        let j = data.aba.get_mut(i).ok_or_else(internal)?;
        let sqd = subspace(kind, qd);
        let vi = if parent == 0 {
            sqd
        } else {
            x.act_inv_motion(vp).add(&sqd)
        };
        *vi_out = vi;
        j.c = vi.cross(&sqd);
        j.set_inertia(inertia);
        j.pa = vi.cross_force(&inertia.mul_motion(&vi));
    }
    // Pass 2: articulated inertias and bias forces, leaves to root.
    let mut scale = f64::MIN_POSITIVE;
    for i in (1..nj).rev() {
        let parent = *model.parents.get(i).ok_or_else(internal)?;
        let kind = model.kinds.get(i).ok_or_else(internal)?;
        let (head, tail) = data.aba.split_at_mut(i);
        let j = tail.first_mut().ok_or_else(internal)?;
        let u = ia_times_s(j, kind);
        let d = project(kind, &u);
        if !d.is_finite() {
            return Err(DynError::NonFinite {
                what: "articulated inertia (forward_dynamics)",
            });
        }
        scale = scale.max(d.abs());
        if d.is_nan() || d <= 1e-14 * scale {
            return Err(DynError::Singular {
                what: "mass matrix",
            });
        }
        let d_inv = 1.0 / d;
        let tau_u = *tau.get(i - 1).ok_or_else(internal)? - project(kind, &j.pa);
        j.u = u;
        j.d_inv = d_inv;
        j.tau_u = tau_u;
        if parent > 0 {
            // Iᵃ = Iᴬ − U D⁻¹ Uᵀ (blocks), pᵃ = pᴬ + Iᵃc + U D⁻¹u.
            let ua = u.angular * d_inv;
            let ul = u.linear * d_inv;
            let ia_a = j.ia_a - ua * u.angular.transpose();
            let ia_b = j.ia_b - ua * u.linear.transpose();
            let ia_c = j.ia_c - ul * u.linear.transpose();
            let c = j.c;
            let iac = j.mul_motion(&c);
            let k = (tau_u - u.angular.dot(&c.angular) - u.linear.dot(&c.linear)) * d_inv;
            let pa = j.pa.add(&iac).add_scaled(k, &u);
            let x = data.li_m_i.get(i).ok_or_else(internal)?;
            let p = head.get_mut(parent).ok_or_else(internal)?;
            add_transformed(p, x, &ia_a, &ia_b, &ia_c);
            p.pa.add_assign(&x.act_force(&pa));
        }
    }
    // Pass 3: accelerations, root to leaves (a₀ = −g).
    if let Some(a0) = data.a.first_mut() {
        *a0 = Motion {
            angular: Vec3::zeros(),
            linear: -model.gravity,
        };
    }
    for i in 1..nj {
        let parent = *model.parents.get(i).ok_or_else(internal)?;
        let kind = model.kinds.get(i).ok_or_else(internal)?;
        let x = data.li_m_i.get(i).ok_or_else(internal)?;
        let j = data.aba.get(i).ok_or_else(internal)?;
        let (ah, at) = data.a.split_at_mut(i);
        let ap = ah.get(parent).ok_or_else(internal)?;
        let a1 = x.act_inv_motion(ap).add(&j.c);
        let qdd = (j.tau_u - j.u.angular.dot(&a1.angular) - j.u.linear.dot(&a1.linear)) * j.d_inv;
        *data.ddq.get_mut(i - 1).ok_or_else(internal)? = qdd;
        *at.first_mut().ok_or_else(internal)? = a1.add(&subspace(kind, qdd));
    }
    Ok(())
}
