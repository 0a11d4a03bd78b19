//! High-order RNEA: τ, τ̇, τ̈ of τ = M(q)q̈ + c(q, q̇) + g(q) along a motion with known
//! derivatives q, q̇, q̈, q⁽³⁾, q⁽⁴⁾, and g, ġ, g̈ along (q, q̇, q̈) — each in one forward and
//! one backward recursion (O(n)), no M, Ṁ or M̈ formed.
//!
//! This is the "recursive numerical Newton–Euler algorithm: forward recursion of motion
//! variables up to 4th differential order, backward recursion of second time derivatives of
//! forces and moments" of the 001 slides (001_531fe8eb57572bd9.txt, "Computed Torque"), which
//! gives τ̈ = M q⁽⁴⁾ + 2Ṁ q⁽³⁾ + M̈ q̈ + c̈ + g̈ (DESIGN §3).
//!
//! # Method
//! All vectors are components in the moving body frames, so their time derivatives are
//! component derivatives. With `λ` the parent of joint `i`, `X = λMᵢ(qᵢ) = P·exp(qᵢŜ)` and
//! `Ŝ = Sᵢ×` the spatial cross product by the joint axis, a vector `w` of the parent frame
//! appears in frame `i` as `y = exp(−qᵢŜ) P⁻¹ w`, hence (Faà di Bruno, Ŝ commuting with
//! `exp(qŜ)`) with `zₖ = P⁻¹·exp(−qŜ)·w⁽ᵏ⁾` (i.e. `X⁻¹ w⁽ᵏ⁾`):
//!
//! ```text
//! y′   = z₁ − q̇ Ŝz₀
//! y″   = z₂ − 2q̇ Ŝz₁ − q̈ Ŝz₀ + q̇² Ŝ²z₀
//! y‴   = z₃ − 3q̇ Ŝz₂ − 3q̈ Ŝz₁ + 3q̇² Ŝ²z₁ − q⁽³⁾ Ŝz₀ + 3q̇q̈ Ŝ²z₀ − q̇³ Ŝ³z₀
//! ```
//!
//! Velocities: `vᵢ⁽ᵏ⁾ = y⁽ᵏ⁾(v_λ) + Sᵢ qᵢ⁽ᵏ⁺¹⁾`, k = 0..3, from `v₀ ≡ 0`. Gravity: `γᵢ = X⁻¹γ_λ`
//! from `γ₀ = −g`, k = 0..2. Forces, with `hₖ = Iᵢvᵢ⁽ᵏ⁾`:
//! `f = I(v′ + γ) + v ×* h₀`, `f′ = I(v″ + γ′) + v′ ×* h₀ + v ×* h₁`,
//! `f″ = I(v‴ + γ″) + v″ ×* h₀ + 2v′ ×* h₁ + v ×* h₂`. Backward, with `Ŝ* = Sᵢ×*`:
//! `f_λ⁽ᵏ⁾ += X*·Fₖ`, `F₀ = f`, `F₁ = f′ + q̇ Ŝ*f`, `F₂ = f″ + 2q̇ Ŝ*f′ + q̈ Ŝ*f + q̇² Ŝ*²f`,
//! and `τᵢ⁽ᵏ⁾ = Sᵢᵀ fᵢ⁽ᵏ⁾`.

use nalgebra::DVector;

use crate::algorithms::{at, at_mut, project, root_acceleration, subspace, update_placements};
use crate::data::{Data, check_out, check_vec};
use crate::error::Result;
use crate::model::JointKind;
use crate::model::Model;
use crate::spatial::{Force, Motion, Vec3};

/// How much of the high-order RNEA to compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HighOrderOptions {
    /// Include gravity (τ of eq. (1)); `false` gives the gravity-free τ − g, τ̇ − ġ, τ̈ − g̈.
    pub gravity: bool,
    /// Compute τ̈ (needs q⁽⁴⁾); `false` stops at τ̇ (what q⁽³⁾ from the state needs) and
    /// leaves `data.ddtau` untouched.
    pub second_derivative: bool,
}

impl Default for HighOrderOptions {
    fn default() -> Self {
        Self {
            gravity: true,
            second_derivative: true,
        }
    }
}

/// The three outputs of [`rnea_derivatives`], borrowed from [`Data`].
#[derive(Debug, Clone, Copy)]
pub struct TorqueDerivatives<'d> {
    /// τ (size nv).
    pub tau: &'d DVector<f64>,
    /// τ̇ (size nv).
    pub dtau: &'d DVector<f64>,
    /// τ̈ (size nv).
    pub ddtau: &'d DVector<f64>,
}

/// τ, τ̇, τ̈ of τ(t) = M(q)q̈ + c(q, q̇) + g(q) along a motion through (q, q̇, q̈, q⁽³⁾, q⁽⁴⁾) =
/// (`q`, `v`, `a`, `jerk`, `snap`) — one forward recursion of motion variables up to 4th order
/// and one backward recursion of forces up to 2nd order (001 slides, "Recursive numerical
/// Newton–Euler algorithm"; DESIGN §3). τ̈ = M q⁽⁴⁾ + 2Ṁ q⁽³⁾ + M̈ q̈ + c̈ + g̈.
/// Writes `data.tau`, `data.dtau`, `data.ddtau`, `data.vd`, `data.fd`.
pub fn rnea_derivatives<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
    jerk: &[f64],
    snap: &[f64],
) -> Result<TorqueDerivatives<'d>> {
    rnea_derivatives_with(
        model,
        data,
        q,
        v,
        a,
        jerk,
        Some(snap),
        HighOrderOptions::default(),
    )
}

/// [`rnea_derivatives`] with options: leave gravity out, and/or stop at τ̇ (then `snap` may be
/// `None` and `ddtau` in the result is whatever `data.ddtau` held before).
#[allow(clippy::too_many_arguments)]
pub fn rnea_derivatives_with<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
    jerk: &[f64],
    snap: Option<&[f64]>,
    options: HighOrderOptions,
) -> Result<TorqueDerivatives<'d>> {
    data.check(model)?;
    let nv = model.nv();
    check_vec("q", q, nv)?;
    check_vec("v", v, nv)?;
    check_vec("a", a, nv)?;
    check_vec("jerk", jerk, nv)?;
    let snap = if options.second_derivative {
        let s = snap.ok_or(crate::DynError::DimensionMismatch {
            what: "snap",
            expected: nv,
            got: 0,
        })?;
        check_vec("snap", s, nv)?;
        Some(s)
    } else {
        None
    };
    high_order_unchecked(model, data, q, [v, a, jerk], snap, options.gravity)?;
    check_out("tau (rnea_derivatives result)", data.tau.as_slice())?;
    check_out("dtau (rnea_derivatives result)", data.dtau.as_slice())?;
    if snap.is_some() {
        check_out("ddtau (rnea_derivatives result)", data.ddtau.as_slice())?;
    }
    let d: &'d Data = data;
    Ok(TorqueDerivatives {
        tau: &d.tau,
        dtau: &d.dtau,
        ddtau: &d.ddtau,
    })
}

/// τ and τ̇ only (the first time derivative along (q, q̇, q̈, q⁽³⁾)), with gravity.
pub fn rnea_first_derivative<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
    jerk: &[f64],
) -> Result<(&'d DVector<f64>, &'d DVector<f64>)> {
    let r = rnea_derivatives_with(
        model,
        data,
        q,
        v,
        a,
        jerk,
        None,
        HighOrderOptions {
            gravity: true,
            second_derivative: false,
        },
    )?;
    Ok((r.tau, r.dtau))
}

/// τ, τ̇, τ̈ along a motion whose q⁽³⁾ and q⁽⁴⁾ are functions of the first-order result, as
/// in feedback linearization of elastic joints (001 slides, "Feedback linearization": q⁽³⁾
/// from the differentiated link equation (1), which needs τ̇_rnea(q, q̇, q̈, 0), then
/// q⁽⁴⁾ = v from the outer loop) — the high-order RNEA of [`rnea_derivatives`] (001 slides,
/// "Recursive numerical Newton–Euler algorithm"; DESIGN §3) run in two stages that share
/// the forward recursion:
///
/// 1. τ and τ̇₀ = τ̇(q, q̇, q̈, 0) (one first-order pass, as [`rnea_first_derivative`] with
///    zero jerk) in `data.tau`, `data.dtau`; `jerk` is zeroed first;
/// 2. `rates(data, jerk, snap)` sets q⁽³⁾ and q⁽⁴⁾ (it may read `data.tau`, `data.dtau`,
///    and the Cholesky factor `data.chol` of an earlier [`crate::cholesky`]);
/// 3. the second-order continuation at (q, q̇, q̈, q⁽³⁾, q⁽⁴⁾): v, v′, γ, γ′, γ″, the
///    subtree forces f and the per-body products of stage 1 are reused, only v″, v‴, f′, f″
///    are computed.
///
/// On return `data.tau`, `data.dtau`, `data.ddtau` are those of
/// `rnea_derivatives(q, v, a, jerk, snap)` (to rounding). With gravity. Allocation free.
///
/// # Errors
/// Sizes that do not fit or non-finite results ([`crate::DynError`], converted into `E`), and
/// any error of `rates`.
#[allow(clippy::too_many_arguments)]
pub fn rnea_derivatives_staged<'d, E, F>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
    jerk: &mut [f64],
    snap: &mut [f64],
    rates: F,
) -> core::result::Result<TorqueDerivatives<'d>, E>
where
    E: From<crate::DynError>,
    F: FnOnce(&Data, &mut [f64], &mut [f64]) -> core::result::Result<(), E>,
{
    data.check(model)?;
    let nv = model.nv();
    check_vec("q", q, nv)?;
    check_vec("v", v, nv)?;
    check_vec("a", a, nv)?;
    if jerk.len() != nv || snap.len() != nv {
        return Err(crate::DynError::DimensionMismatch {
            what: "jerk/snap buffers",
            expected: nv,
            got: if jerk.len() != nv {
                jerk.len()
            } else {
                snap.len()
            },
        }
        .into());
    }
    jerk.fill(0.0);
    staged_first(model, data, q, v, a)?;
    check_out("tau (rnea_derivatives_staged result)", data.tau.as_slice())?;
    check_out(
        "dtau (rnea_derivatives_staged, zero jerk)",
        data.dtau.as_slice(),
    )?;
    rates(data, jerk, snap)?;
    check_vec("jerk", jerk, nv)?;
    check_vec("snap", snap, nv)?;
    high_order_continue(model, data, [v, a, jerk], snap)?;
    check_out(
        "dtau (rnea_derivatives_staged result)",
        data.dtau.as_slice(),
    )?;
    check_out(
        "ddtau (rnea_derivatives_staged result)",
        data.ddtau.as_slice(),
    )?;
    let d: &'d Data = data;
    Ok(TorqueDerivatives {
        tau: &d.tau,
        dtau: &d.dtau,
        ddtau: &d.ddtau,
    })
}

/// `Sᵢ × m` (spatial cross product by the unit joint motion), skipping the zero half of S.
#[inline(always)]
fn s_cross(kind: &JointKind, m: &Motion) -> Motion {
    match kind {
        JointKind::Revolute { axis } => Motion {
            angular: axis.cross(&m.angular),
            linear: axis.cross(&m.linear),
        },
        JointKind::Prismatic { axis } => Motion {
            angular: Vec3::zeros(),
            linear: axis.cross(&m.angular),
        },
    }
}

/// `Sᵢ ×* f` (spatial cross product on a force), skipping the zero half of S.
#[inline(always)]
fn s_cross_force(kind: &JointKind, f: &Force) -> Force {
    match kind {
        JointKind::Revolute { axis } => Force {
            angular: axis.cross(&f.angular),
            linear: axis.cross(&f.linear),
        },
        JointKind::Prismatic { axis } => Force {
            angular: axis.cross(&f.linear),
            linear: Vec3::zeros(),
        },
    }
}

/// The gravity chain: γ is a pure linear acceleration (zero angular part) in every frame,
/// so `X⁻¹γ = Rᵀγ` and `Sᵢ × (0, γ) = (0, u × γ)` for a revolute joint, 0 for a prismatic one.
/// From `z = [Rᵀγ_λ, Rᵀγ_λ′, Rᵀγ_λ″]` (first `N` used) to γᵢ and its derivatives.
#[inline(always)]
fn gravity_chain_derivatives<const N: usize>(
    kind: &JointKind,
    q1: f64,
    q2: f64,
    z: [Vec3; N],
) -> [Vec3; N] {
    let mut y = z;
    if let JointKind::Revolute { axis } = kind
        && N > 1
    {
        let sz0 = axis.cross(&z[0]);
        y[1] = z[1] - sz0 * q1;
        if N > 2 {
            let sz1 = axis.cross(&z[1]);
            let ssz0 = axis.cross(&sz0);
            y[2] = z[2] - sz1 * (2.0 * q1) - sz0 * q2 + ssz0 * (q1 * q1);
        }
    }
    y
}

/// Apply `P₁…P₃` of the module docs: from `z = [X⁻¹w, X⁻¹w′, X⁻¹w″, X⁻¹w‴]` (first `n`
/// used) to the derivatives `y⁽ᵏ⁾` of `y = X⁻¹w`, for joint rates `d = [q̇, q̈, q⁽³⁾]`.
#[inline(always)]
fn motion_derivatives<const N: usize>(
    kind: &JointKind,
    d: [f64; 3],
    z: [Motion; N],
) -> [Motion; N] {
    let [q1, q2, q3] = d;
    let mut y = z;
    if N > 1 {
        let sz0 = s_cross(kind, &z[0]);
        y[1] = z[1].add_scaled(-q1, &sz0);
        if N > 2 {
            let sz1 = s_cross(kind, &z[1]);
            let ssz0 = s_cross(kind, &sz0);
            y[2] = z[2]
                .add_scaled(-2.0 * q1, &sz1)
                .add_scaled(-q2, &sz0)
                .add_scaled(q1 * q1, &ssz0);
            if N > 3 {
                let sz2 = s_cross(kind, &z[2]);
                let ssz1 = s_cross(kind, &sz1);
                let sssz0 = s_cross(kind, &ssz0);
                y[3] = z[3]
                    .add_scaled(-3.0 * q1, &sz2)
                    .add_scaled(-3.0 * q2, &sz1)
                    .add_scaled(3.0 * q1 * q1, &ssz1)
                    .add_scaled(-q3, &sz0)
                    .add_scaled(3.0 * q1 * q2, &ssz0)
                    .add_scaled(-q1 * q1 * q1, &sssz0);
            }
        }
    }
    y
}

/// Derivatives of `X*·f` in the child frame: `F₀ = f`, `F₁ = f′ + q̇ Ŝ*f`,
/// `F₂ = f″ + 2q̇ Ŝ*f′ + q̈ Ŝ*f + q̇² Ŝ*²f` (first `N` used).
#[inline(always)]
fn force_derivatives<const N: usize>(
    kind: &JointKind,
    q1: f64,
    q2: f64,
    f: [Force; N],
) -> [Force; N] {
    let mut out = f;
    if N > 1 {
        let sf0 = s_cross_force(kind, &f[0]);
        out[1] = f[1].add_scaled(q1, &sf0);
        if N > 2 {
            let sf1 = s_cross_force(kind, &f[1]);
            let ssf0 = s_cross_force(kind, &sf0);
            out[2] = f[2]
                .add_scaled(2.0 * q1, &sf1)
                .add_scaled(q2, &sf0)
                .add_scaled(q1 * q1, &ssf0);
        }
    }
    out
}

/// `v + (0, γ)`: an acceleration-level motion plus the (purely linear) gravity term.
#[inline(always)]
fn with_gravity_term(v: &Motion, gamma: &Vec3) -> Motion {
    Motion {
        angular: v.angular,
        linear: v.linear + gamma,
    }
}

/// The high-order recursion; `rates = [q̇, q̈, q⁽³⁾]`, `snap = q⁽⁴⁾` (None: stop at τ̇).
#[allow(clippy::indexing_slicing)] // constant indices into fixed-size arrays only
pub(crate) fn high_order_unchecked(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    rates: [&[f64]; 3],
    snap: Option<&[f64]>,
    with_gravity: bool,
) -> Result<()> {
    let [v, a, jerk] = rates;
    update_placements(model, data, q);
    let nj = model.njoints();
    let g0 = if with_gravity {
        root_acceleration(model)
    } else {
        Motion::ZERO
    };
    // data.vd[i] = [v, v′, v″, v‴]; data.gd[i] = [γ, γ′, γ″]; data.fd[i] = [f, f′, f″].
    *at_mut(&mut data.vd, 0)? = [Motion::ZERO; 4];
    *at_mut(&mut data.gd, 0)? = [g0.linear, Vec3::zeros(), Vec3::zeros()];
    let second = snap.is_some();
    for i in 1..nj {
        let parent = *at(&model.parents, i)?;
        let kind = at(&model.kinds, i)?;
        let x = *at(&data.li_m_i, i)?;
        let k = i - 1;
        let q1 = *at(v, k)?;
        let q2 = *at(a, k)?;
        let q3 = *at(jerk, k)?;
        let s = subspace(kind, 1.0);
        let vp = *at(&data.vd, parent)?;
        let gp = *at(&data.gd, parent)?;
        let inertia = at(&model.inertias, i)?;
        let (vi, gi, fi) = if second {
            let q4 = match snap {
                Some(s4) => *at(s4, k)?,
                None => 0.0,
            };
            let z = [
                x.act_inv_motion(&vp[0]),
                x.act_inv_motion(&vp[1]),
                x.act_inv_motion(&vp[2]),
                x.act_inv_motion(&vp[3]),
            ];
            let y = motion_derivatives(kind, [q1, q2, q3], z);
            let vi = [
                y[0].add_scaled(q1, &s),
                y[1].add_scaled(q2, &s),
                y[2].add_scaled(q3, &s),
                y[3].add_scaled(q4, &s),
            ];
            let rt = x.rotation.transpose();
            let gi = gravity_chain_derivatives(kind, q1, q2, [rt * gp[0], rt * gp[1], rt * gp[2]]);
            let h0 = inertia.mul_motion(&vi[0]);
            let h1 = inertia.mul_motion(&vi[1]);
            let h2 = inertia.mul_motion(&vi[2]);
            let f0 = inertia
                .mul_motion(&with_gravity_term(&vi[1], &gi[0]))
                .add(&vi[0].cross_force(&h0));
            let f1 = inertia
                .mul_motion(&with_gravity_term(&vi[2], &gi[1]))
                .add(&vi[1].cross_force(&h0))
                .add(&vi[0].cross_force(&h1));
            let f2 = inertia
                .mul_motion(&with_gravity_term(&vi[3], &gi[2]))
                .add(&vi[2].cross_force(&h0))
                .add_scaled(2.0, &vi[1].cross_force(&h1))
                .add(&vi[0].cross_force(&h2));
            (vi, gi, [f0, f1, f2])
        } else {
            let z = [
                x.act_inv_motion(&vp[0]),
                x.act_inv_motion(&vp[1]),
                x.act_inv_motion(&vp[2]),
            ];
            let y = motion_derivatives(kind, [q1, q2, q3], z);
            let vi = [
                y[0].add_scaled(q1, &s),
                y[1].add_scaled(q2, &s),
                y[2].add_scaled(q3, &s),
                Motion::ZERO,
            ];
            let rt = x.rotation.transpose();
            let g2 = gravity_chain_derivatives(kind, q1, q2, [rt * gp[0], rt * gp[1]]);
            let gi = [g2[0], g2[1], Vec3::zeros()];
            let h0 = inertia.mul_motion(&vi[0]);
            let h1 = inertia.mul_motion(&vi[1]);
            let f0 = inertia
                .mul_motion(&with_gravity_term(&vi[1], &gi[0]))
                .add(&vi[0].cross_force(&h0));
            let f1 = inertia
                .mul_motion(&with_gravity_term(&vi[2], &gi[1]))
                .add(&vi[1].cross_force(&h0))
                .add(&vi[0].cross_force(&h1));
            (vi, gi, [f0, f1, Force::ZERO])
        };
        *at_mut(&mut data.vd, i)? = vi;
        *at_mut(&mut data.gd, i)? = gi;
        *at_mut(&mut data.fd, i)? = fi;
    }
    for i in (1..nj).rev() {
        let parent = *at(&model.parents, i)?;
        let kind = at(&model.kinds, i)?;
        let fi = *at(&data.fd, i)?;
        let k = i - 1;
        *at_mut(data.tau.as_mut_slice(), k)? = project(kind, &fi[0]);
        *at_mut(data.dtau.as_mut_slice(), k)? = project(kind, &fi[1]);
        if second {
            *at_mut(data.ddtau.as_mut_slice(), k)? = project(kind, &fi[2]);
        }
        if parent > 0 {
            let x = *at(&data.li_m_i, i)?;
            let q1 = *at(v, k)?;
            let q2 = *at(a, k)?;
            let fp = at_mut(&mut data.fd, parent)?;
            if second {
                let big = force_derivatives(kind, q1, q2, fi);
                for (dst, src) in fp.iter_mut().zip(&big) {
                    dst.add_assign(&x.act_force(src));
                }
            } else {
                let big = force_derivatives(kind, q1, q2, [fi[0], fi[1]]);
                for (dst, src) in fp.iter_mut().zip(&big) {
                    dst.add_assign(&x.act_force(src));
                }
            }
        }
    }
    Ok(())
}

/// Stage 1 of [`rnea_derivatives_staged`]: the first-order pass of [`high_order_unchecked`]
/// at (q, q̇, q̈, 0) with gravity (same operations, so the same τ, τ̇₀), which also computes γ″
/// (it depends on q̇, q̈ only) and keeps, per body, `[Ŝz₀, Ŝz₁, Ŝ²z₀]`, `Iv`, `Iv′` and the
/// local f′ at zero jerk in `data.staged` for [`high_order_continue`].
#[allow(clippy::indexing_slicing)] // constant indices into fixed-size arrays only
fn staged_first(model: &Model, data: &mut Data, q: &[f64], v: &[f64], a: &[f64]) -> Result<()> {
    update_placements(model, data, q);
    let nj = model.njoints();
    *at_mut(&mut data.vd, 0)? = [Motion::ZERO; 4];
    *at_mut(&mut data.gd, 0)? = [
        root_acceleration(model).linear,
        Vec3::zeros(),
        Vec3::zeros(),
    ];
    for i in 1..nj {
        let parent = *at(&model.parents, i)?;
        let kind = at(&model.kinds, i)?;
        let x = *at(&data.li_m_i, i)?;
        let k = i - 1;
        let q1 = *at(v, k)?;
        let q2 = *at(a, k)?;
        let s = subspace(kind, 1.0);
        let vp = *at(&data.vd, parent)?;
        let gp = *at(&data.gd, parent)?;
        let inertia = at(&model.inertias, i)?;
        let z0 = x.act_inv_motion(&vp[0]);
        let z1 = x.act_inv_motion(&vp[1]);
        let z2 = x.act_inv_motion(&vp[2]);
        let sz0 = s_cross(kind, &z0);
        let sz1 = s_cross(kind, &z1);
        let ssz0 = s_cross(kind, &sz0);
        let v0 = z0.add_scaled(q1, &s);
        let v1 = z1.add_scaled(-q1, &sz0).add_scaled(q2, &s);
        let v2 = z2
            .add_scaled(-2.0 * q1, &sz1)
            .add_scaled(-q2, &sz0)
            .add_scaled(q1 * q1, &ssz0);
        let rt = x.rotation.transpose();
        let gi = gravity_chain_derivatives(kind, q1, q2, [rt * gp[0], rt * gp[1], rt * gp[2]]);
        let h0 = inertia.mul_motion(&v0);
        let h1 = inertia.mul_motion(&v1);
        let f0 = inertia
            .mul_motion(&with_gravity_term(&v1, &gi[0]))
            .add(&v0.cross_force(&h0));
        let f1 = inertia
            .mul_motion(&with_gravity_term(&v2, &gi[1]))
            .add(&v1.cross_force(&h0))
            .add(&v0.cross_force(&h1));
        *at_mut(&mut data.vd, i)? = [v0, v1, v2, Motion::ZERO];
        *at_mut(&mut data.gd, i)? = gi;
        *at_mut(&mut data.fd, i)? = [f0, f1, Force::ZERO];
        *at_mut(&mut data.staged, i)? = ([sz0, sz1, ssz0], [h0, h1, f1]);
    }
    for i in (1..nj).rev() {
        let parent = *at(&model.parents, i)?;
        let kind = at(&model.kinds, i)?;
        let fi = *at(&data.fd, i)?;
        let k = i - 1;
        *at_mut(data.tau.as_mut_slice(), k)? = project(kind, &fi[0]);
        *at_mut(data.dtau.as_mut_slice(), k)? = project(kind, &fi[1]);
        if parent > 0 {
            let x = *at(&data.li_m_i, i)?;
            let q1 = *at(v, k)?;
            let q2 = *at(a, k)?;
            let big = force_derivatives(kind, q1, q2, [fi[0], fi[1]]);
            let fp = at_mut(&mut data.fd, parent)?;
            for (dst, src) in fp.iter_mut().zip(&big) {
                dst.add_assign(&x.act_force(src));
            }
        }
    }
    Ok(())
}

/// Stage 3 of [`rnea_derivatives_staged`]: after [`staged_first`] (v, v′, v″ at zero jerk in
/// `data.vd`, γ, γ′, γ″ in `data.gd`, the subtree forces f in `data.fd[i][0]`, the per-body
/// intermediates in `data.staged`), the second-order recursion at `rates = [q̇, q̈, q⁽³⁾]`,
/// `snap = q⁽⁴⁾`: only z₂ = X⁻¹v″_λ and z₃ = X⁻¹v‴_λ are transformed (module docs for y″, y‴),
/// and the local f′ is the stage-1 one plus I(v″ − v″|₀), f′ being linear in v″.
/// Writes `data.dtau` (at q⁽³⁾), `data.ddtau`, `data.vd`, `data.fd`; `data.tau` stays.
#[allow(clippy::indexing_slicing)] // constant indices into fixed-size arrays only
fn high_order_continue(
    model: &Model,
    data: &mut Data,
    rates: [&[f64]; 3],
    snap: &[f64],
) -> Result<()> {
    let [v, a, jerk] = rates;
    let nj = model.njoints();
    for i in 1..nj {
        let parent = *at(&model.parents, i)?;
        let kind = at(&model.kinds, i)?;
        let x = *at(&data.li_m_i, i)?;
        let k = i - 1;
        let q1 = *at(v, k)?;
        let q2 = *at(a, k)?;
        let q3 = *at(jerk, k)?;
        let q4 = *at(snap, k)?;
        let s = subspace(kind, 1.0);
        let old = *at(&data.vd, i)?;
        let vp = *at(&data.vd, parent)?;
        let ([sz0, sz1, ssz0], [h0, h1, f1_zero]) = *at(&data.staged, i)?;
        let z2 = x.act_inv_motion(&vp[2]);
        let z3 = x.act_inv_motion(&vp[3]);
        let sz2 = s_cross(kind, &z2);
        let ssz1 = s_cross(kind, &sz1);
        let sssz0 = s_cross(kind, &ssz0);
        let v2 = z2
            .add_scaled(-2.0 * q1, &sz1)
            .add_scaled(-q2, &sz0)
            .add_scaled(q1 * q1, &ssz0)
            .add_scaled(q3, &s);
        let v3 = z3
            .add_scaled(-3.0 * q1, &sz2)
            .add_scaled(-3.0 * q2, &sz1)
            .add_scaled(3.0 * q1 * q1, &ssz1)
            .add_scaled(-q3, &sz0)
            .add_scaled(3.0 * q1 * q2, &ssz0)
            .add_scaled(-q1 * q1 * q1, &sssz0)
            .add_scaled(q4, &s);
        let g2 = at(&data.gd, i)?[2];
        let inertia = at(&model.inertias, i)?;
        let h2 = inertia.mul_motion(&v2);
        let f1 = f1_zero.add(&inertia.mul_motion(&v2.add_scaled(-1.0, &old[2])));
        let f2 = inertia
            .mul_motion(&with_gravity_term(&v3, &g2))
            .add(&v2.cross_force(&h0))
            .add_scaled(2.0, &old[1].cross_force(&h1))
            .add(&old[0].cross_force(&h2));
        *at_mut(&mut data.vd, i)? = [old[0], old[1], v2, v3];
        let fi = at_mut(&mut data.fd, i)?;
        fi[1] = f1;
        fi[2] = f2;
    }
    for i in (1..nj).rev() {
        let parent = *at(&model.parents, i)?;
        let kind = at(&model.kinds, i)?;
        let fi = *at(&data.fd, i)?;
        let k = i - 1;
        *at_mut(data.dtau.as_mut_slice(), k)? = project(kind, &fi[1]);
        *at_mut(data.ddtau.as_mut_slice(), k)? = project(kind, &fi[2]);
        if parent > 0 {
            let x = *at(&data.li_m_i, i)?;
            let q1 = *at(v, k)?;
            let q2 = *at(a, k)?;
            // fi[0] is already the subtree total of stage 1: transport orders 1 and 2 only.
            let big = force_derivatives(kind, q1, q2, fi);
            let fp = at_mut(&mut data.fd, parent)?;
            fp[1].add_assign(&x.act_force(&big[1]));
            fp[2].add_assign(&x.act_force(&big[2]));
        }
    }
    Ok(())
}

/// g, ġ, g̈ of g(q(t)) along a motion through (q, q̇, q̈) = (`q`, `v`, `a`), in O(n):
/// ġ = ∂g/∂q q̇, g̈ = ∂g/∂q q̈ + q̇ᵀ ∂²g/∂q² q̇ (DESIGN §3; the ġ, g̈ of eq. (13) of
/// 000_daacad520e10b47d.txt), from the subtree mass moments (`gravity_moments`). Writes
/// `data.g`, `data.dg`, `data.ddg` (and the scratch `data.gd`).
pub fn gravity_derivatives<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) -> Result<(&'d DVector<f64>, &'d DVector<f64>, &'d DVector<f64>)> {
    data.check(model)?;
    let nv = model.nv();
    check_vec("q", q, nv)?;
    check_vec("v", v, nv)?;
    check_vec("a", a, nv)?;
    update_placements(model, data, q);
    gravity_moments(model, data, v, a)?;
    check_out("g (gravity_derivatives result)", data.g.as_slice())?;
    check_out("dg (gravity_derivatives result)", data.dg.as_slice())?;
    check_out("ddg (gravity_derivatives result)", data.ddg.as_slice())?;
    let d: &'d Data = data;
    Ok((&d.g, &d.dg, &d.ddg))
}

/// g, ġ, g̈ for [`gravity_derivatives`] (placements already updated) from the subtree first
/// mass moments instead of spatial forces. The weight of the subtree of body `i` in frame `i`
/// is the force `(hᵢ × γᵢ, mᵢγᵢ)`, with mᵢ its mass and hᵢ = Σⱼ mⱼcⱼ its first mass moment
/// (cⱼ the centres of mass in frame `i`), so gᵢ = Sᵢᵀ of it: `uᵢ·(hᵢ × γᵢ)` for a revolute
/// joint, `mᵢ uᵢ·γᵢ` for a prismatic one (DESIGN §3; the g of eq. (13) of
/// 000_daacad520e10b47d.txt), and ġ, g̈ follow by the product rule from the component
/// derivatives γ′, γ″ (forward, as in the module docs) and h′, h″ (backward: a revolute child
/// adds `R[h, h′ + q̇ u×h, h″ + 2q̇ u×h′ + q̈ u×h + q̇² u×(u×h)]` and m·p to order 0, a
/// prismatic one `R[h, h′ + m u q̇, h″ + m u q̈]` and m·p). Writes `data.g`, `data.dg`,
/// `data.ddg`, `data.gd`, `data.mass_moments`, `data.subtree_mass`.
fn gravity_moments(model: &Model, data: &mut Data, v: &[f64], a: &[f64]) -> Result<()> {
    let nj = model.njoints();
    *at_mut(&mut data.gd, 0)? = [
        root_acceleration(model).linear,
        Vec3::zeros(),
        Vec3::zeros(),
    ];
    for i in 1..nj {
        let parent = *at(&model.parents, i)?;
        let kind = at(&model.kinds, i)?;
        let rt = at(&data.li_m_i, i)?.rotation.transpose();
        let k = i - 1;
        let q1 = *at(v, k)?;
        let q2 = *at(a, k)?;
        let [g0, g1, g2] = *at(&data.gd, parent)?;
        let gi = gravity_chain_derivatives(kind, q1, q2, [rt * g0, rt * g1, rt * g2]);
        *at_mut(&mut data.gd, i)? = gi;
        let inertia = at(&model.inertias, i)?;
        *at_mut(&mut data.mass_moments, i)? =
            [inertia.com * inertia.mass, Vec3::zeros(), Vec3::zeros()];
        *at_mut(&mut data.subtree_mass, i)? = inertia.mass;
    }
    for i in (1..nj).rev() {
        let parent = *at(&model.parents, i)?;
        let kind = at(&model.kinds, i)?;
        let k = i - 1;
        let [h0, h1, h2] = *at(&data.mass_moments, i)?;
        let m = *at(&data.subtree_mass, i)?;
        let [y0, y1, y2] = *at(&data.gd, i)?;
        let (g, dg, ddg) = match kind {
            JointKind::Revolute { axis } => {
                // u·(h × γ) = h·(γ × u).
                let e0 = y0.cross(axis);
                let e1 = y1.cross(axis);
                let e2 = y2.cross(axis);
                (
                    h0.dot(&e0),
                    h1.dot(&e0) + h0.dot(&e1),
                    h2.dot(&e0) + 2.0 * h1.dot(&e1) + h0.dot(&e2),
                )
            }
            JointKind::Prismatic { axis } => {
                (m * axis.dot(&y0), m * axis.dot(&y1), m * axis.dot(&y2))
            }
        };
        *at_mut(data.g.as_mut_slice(), k)? = g;
        *at_mut(data.dg.as_mut_slice(), k)? = dg;
        *at_mut(data.ddg.as_mut_slice(), k)? = ddg;
        if parent > 0 {
            let x = *at(&data.li_m_i, i)?;
            let q1 = *at(v, k)?;
            let q2 = *at(a, k)?;
            let [k1, k2] = match kind {
                JointKind::Revolute { axis } => {
                    let uh0 = axis.cross(&h0);
                    let uh1 = axis.cross(&h1);
                    let uuh0 = axis.cross(&uh0);
                    [
                        h1 + uh0 * q1,
                        h2 + uh1 * (2.0 * q1) + uh0 * q2 + uuh0 * (q1 * q1),
                    ]
                }
                JointKind::Prismatic { axis } => [h1 + axis * (m * q1), h2 + axis * (m * q2)],
            };
            let hp = at_mut(&mut data.mass_moments, parent)?;
            let [p0, p1, p2] = hp;
            *p0 += x.rotation * h0 + x.translation * m;
            *p1 += x.rotation * k1;
            *p2 += x.rotation * k2;
            *at_mut(&mut data.subtree_mass, parent)? += m;
        }
    }
    Ok(())
}
