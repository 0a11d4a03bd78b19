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

use nalgebra::DVector;

use crate::algorithms::{internal, subspace, update_placements};
use crate::data::{Data, check_out, check_vec};
use crate::error::{DynError, Result};
use crate::model::{JointKind, Model};
use crate::spatial::{Force, Inertia, Motion, Se3, Sym3, Vec3};

/// A general 3×3 matrix by its rows.
type Rows3 = [Vec3; 3];

/// `B v` for B given by rows.
#[inline]
fn rows_mul(b: &Rows3, v: &Vec3) -> Vec3 {
    let [b0, b1, b2] = b;
    Vec3::new(b0.dot(v), b1.dot(v), b2.dot(v))
}

/// `Bᵀ w` for B given by rows.
#[inline]
fn rows_tr_mul(b: &Rows3, w: &Vec3) -> Vec3 {
    let [b0, b1, b2] = b;
    b0 * w.x + b1 * w.y + b2 * w.z
}

/// The per-joint quantities of the articulated-body algorithm, all in joint frame `i`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct AbaJoint {
    /// Articulated-body inertia Iᴬᵢ, angular–angular block `A` (force moment n = Aω + Bv).
    ia_a: Sym3,
    /// Iᴬᵢ, angular–linear block `B` by rows (n = Aω + Bv, f = Bᵀω + Cv).
    ia_b: Rows3,
    /// Iᴬᵢ, linear–linear block `C`.
    ia_c: Sym3,
    /// Articulated bias force pᴬᵢ.
    pa: Force,
    /// Velocity-product acceleration cᵢ = vᵢ × Sᵢq̇ᵢ.
    c: Motion,
    /// Uᵢ = IᴬᵢSᵢ.
    u: Force,
    /// 1 / Dᵢ, Dᵢ = SᵢᵀIᴬᵢSᵢ.
    d_inv: f64,
    /// uᵢ = τᵢ − Sᵢᵀpᴬᵢ.
    tau_u: f64,
}

impl AbaJoint {
    /// Set Iᴬ to the rigid-body inertia `i`: A = I_c + m(|c|²E − ccᵀ), B = m ĉ, C = m E.
    #[inline]
    fn set_inertia(&mut self, i: &Inertia) {
        self.ia_a = Sym3::from_upper(&i.inertia_origin());
        let h = i.com * i.mass;
        self.ia_b = [
            Vec3::new(0.0, -h.z, h.y),
            Vec3::new(h.z, 0.0, -h.x),
            Vec3::new(-h.y, h.x, 0.0),
        ];
        self.ia_c = Sym3::diagonal(i.mass);
    }

    /// Iᴬ m.
    #[inline]
    fn mul_motion(&self, m: &Motion) -> Force {
        Force {
            angular: self.ia_a.mul(&m.angular) + rows_mul(&self.ia_b, &m.linear),
            linear: rows_tr_mul(&self.ia_b, &m.angular) + self.ia_c.mul(&m.linear),
        }
    }
}

/// Add `λXᵢ* Iᵃ ⁱXλ` (an inertia in frame i given by its blocks A, B, C) to `target`
/// (in frame λ), `x = λMᵢ`: first the rotation R(·)Rᵀ of each block, then the shift by p
/// (frame i's origin in λ): C′ = C, B′ = B + p̂C, A′ = A − Bp̂ − (Bp̂)ᵀ − p̂Cp̂ = A − B′p̂ − (Bp̂)ᵀ
/// (with `M p̂` having the rows `mₖ × p`).
#[inline]
fn add_transformed(target: &mut AbaJoint, x: &Se3, a: &Sym3, b: &Rows3, c: &Sym3) {
    let r = &x.rotation;
    let rows = [
        Vec3::new(r.m11, r.m12, r.m13),
        Vec3::new(r.m21, r.m22, r.m23),
        Vec3::new(r.m31, r.m32, r.m33),
    ];
    let a1 = a.rotate(&rows);
    let c1 = c.rotate(&rows);
    // R B Rᵀ by rows: row i is R (Bᵀ rᵢ).
    let [r0, r1, r2] = &rows;
    let b1 = [
        rows_mul(&rows, &rows_tr_mul(b, r0)),
        rows_mul(&rows, &rows_tr_mul(b, r1)),
        rows_mul(&rows, &rows_tr_mul(b, r2)),
    ];
    let p = &x.translation;
    // p̂C: column k is p × cₖ, so row i of p̂C is (p × c₀, p × c₁, p × c₂)ᵢ.
    let (k0, k1, k2) = (
        p.cross(&c1.col(0)),
        p.cross(&c1.col(1)),
        p.cross(&c1.col(2)),
    );
    let [b10, b11, b12] = b1;
    let b2 = [
        b10 + Vec3::new(k0.x, k1.x, k2.x),
        b11 + Vec3::new(k0.y, k1.y, k2.y),
        b12 + Vec3::new(k0.z, k1.z, k2.z),
    ];
    let [b20, b21, b22] = &b2;
    // W = B′p̂ (rows b′ᵢ × p), V = Bp̂ (rows bᵢ × p); A′ᵢⱼ = Aᵢⱼ − Wᵢⱼ − Vⱼᵢ.
    let (w0, w1, w2) = (b20.cross(p), b21.cross(p), b22.cross(p));
    let (v0, v1, v2) = (b10.cross(p), b11.cross(p), b12.cross(p));
    let a2 = Sym3 {
        xx: a1.xx - w0.x - v0.x,
        xy: a1.xy - w0.y - v1.x,
        xz: a1.xz - w0.z - v2.x,
        yy: a1.yy - w1.y - v1.y,
        yz: a1.yz - w1.z - v2.y,
        zz: a1.zz - w2.z - v2.z,
    };
    target.ia_a.add_assign(&a2);
    for (t, b) in target.ia_b.iter_mut().zip(&b2) {
        *t += b;
    }
    target.ia_c.add_assign(&c1);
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
            angular: j.ia_a.mul(axis),
            linear: rows_tr_mul(&j.ia_b, axis),
        },
        JointKind::Prismatic { axis } => Force {
            angular: rows_mul(&j.ia_b, axis),
            linear: j.ia_c.mul(axis),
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
            let ia_a = j.ia_a.sub_outer(&u.angular, d_inv);
            let ul = u.linear * d_inv;
            let [b0, b1, b2] = j.ia_b;
            let ia_b = [
                b0 - ul * u.angular.x,
                b1 - ul * u.angular.y,
                b2 - ul * u.angular.z,
            ];
            let ia_c = j.ia_c.sub_outer(&u.linear, d_inv);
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
