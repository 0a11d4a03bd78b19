//! The gravity Jacobian ∂g/∂q by one recursive pass (no differencing, no nv gravity passes).
//!
//! The formulas are in the documentation of [`gravity_jacobian`].

use nalgebra::DMatrix;

use crate::algorithms::{at, at_mut, root_acceleration, subspace, update_placements};
use crate::data::{Data, check_out, check_vec};
use crate::error::Result;
use crate::model::Model;
use crate::spatial::{Force, Se3};

/// The gravity Jacobian ∂g/∂q (`nv × nv`) of the generalized gravity g(q) of eq. (1) of
/// 000_daacad520e10b47d.txt — the matrix the quasi-static estimate of the 001 slides
/// (g(q̄) + K(q̄ − θ) = 0) needs at every Newton step, and the ∂g/∂q of the regulation
/// conditions (K dominating it). Also writes g(q) itself into `data.g`.
///
/// One forward and one backward pass over the joints, every quantity in the world frame,
/// as Pinocchio's `computeGeneralizedGravityDerivatives`. With Sᵢ the motion subspace of
/// joint i, Iᶜᵢ the composite inertia of its subtree, a_g = −g the root acceleration (the
/// same spatial acceleration for every body at q̇ = 0), fᵢ = Iᶜᵢ a_g the weight carried by
/// joint i, so that gᵢ = Sᵢ · fᵢ: moving q_j turns its subtree with the twist Sⱼ, under
/// which a world-frame inertia changes as İ = Sⱼ ×* I − I Sⱼ× and a subspace as Ṡᵢ = Sⱼ × Sᵢ.
/// Hence, with wⱼ = Sⱼ × a_g, Fᵢ = Iᶜᵢ Sᵢ and hⱼ = Sⱼ ×* fⱼ − Iᶜⱼ wⱼ,
///
/// - for j ⪯ i (j an ancestor of i or i itself): ∂gᵢ/∂qⱼ = (Sⱼ × Sᵢ)·fᵢ + Sᵢ·(Sⱼ ×* fᵢ − Iᶜᵢ wⱼ)
///   = −Fᵢ · wⱼ (the first two terms cancel, since (a × b)·f = −b·(a ×* f));
/// - for j a strict descendant of i: ∂gᵢ/∂qⱼ = Sᵢ · hⱼ (only the subtree of j moves);
/// - 0 when neither joint supports the other.
///
/// Cost O(n · depth) ≤ O(n²) dot products after O(n) spatial operations (about one RNEA for a
/// 7-DoF arm), instead of nv gravity passes. Writes `data.dg_dq` (the result), `data.g`,
/// `data.o_m_i`, `data.os` (here `[Sᵢ, wᵢ]`), `data.oycrb` (composite inertias, world frame)
/// and `data.hg` (here `[Fᵢ, hᵢ]`, world frame). No allocation.
///
/// # Errors
/// [`crate::DynError::DimensionMismatch`] for a `q` of the wrong length or a workspace of
/// another model, [`crate::DynError::NonFinite`] for a non-finite input or output.
///
/// ```
/// use flex_dyn::{samples, Data, gravity, gravity_jacobian};
/// let model = samples::ur5()?;
/// let mut data = Data::new(&model);
/// let q = [0.1, -0.5, 0.3, 0.0, 0.2, 0.0];
/// let jac = gravity_jacobian(&model, &mut data, &q)?.clone();
/// // Column 1 against a central difference of g.
/// let h = 1e-6;
/// let (mut qp, mut qm) = (q, q);
/// qp[1] += h;
/// qm[1] -= h;
/// let gp = gravity(&model, &mut data, &qp)?.clone();
/// let gm = gravity(&model, &mut data, &qm)?.clone();
/// assert!(((gp - gm) / (2.0 * h) - jac.column(1)).amax() < 1e-6);
/// # Ok::<(), flex_dyn::DynError>(())
/// ```
pub fn gravity_jacobian<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
) -> Result<&'d DMatrix<f64>> {
    data.check(model)?;
    check_vec("q", q, model.nv())?;
    gravity_jacobian_unchecked(model, data, q)?;
    check_out("g (gravity_jacobian result)", data.g.as_slice())?;
    check_out("dg_dq (gravity_jacobian result)", data.dg_dq.as_slice())?;
    Ok(&data.dg_dq)
}

fn gravity_jacobian_unchecked(model: &Model, data: &mut Data, q: &[f64]) -> Result<()> {
    update_placements(model, data, q);
    let nj = model.njoints();
    let nv = model.nv();
    let ag = root_acceleration(model);
    *at_mut(&mut data.o_m_i, 0)? = Se3::IDENTITY;
    // Forward pass: world placements, Sᵢ, wᵢ = Sᵢ × a_g and the bodies' world inertias.
    for i in 1..nj {
        let parent = *at(&model.parents, i)?;
        let oi = at(&data.o_m_i, parent)?.compose(at(&data.li_m_i, i)?);
        let s = oi.act_motion(&subspace(at(&model.kinds, i)?, 1.0));
        *at_mut(&mut data.oycrb, i)? = oi.act_inertia(at(&model.inertias, i)?);
        *at_mut(&mut data.os, i)? = [s, s.cross(&ag)];
        *at_mut(&mut data.o_m_i, i)? = oi;
    }
    // Backward pass: composite inertias; row j against its ancestors, column j below them.
    let jac = data.dg_dq.as_mut_slice();
    jac.fill(0.0);
    let g = data.g.as_mut_slice();
    for j in (1..nj).rev() {
        let [sj, wj] = *at(&data.os, j)?;
        let ic = *at(&data.oycrb, j)?;
        let fj = ic.mul_motion(&ag);
        let big_f = ic.mul_motion(&sj);
        let hj: Force = sj.cross_force(&fj).add_scaled(-1.0, &ic.mul_motion(&wj));
        *at_mut(g, j - 1)? = sj.dot(&fj);
        // Column-major: element (r, c) at c * nv + r.
        *at_mut(jac, (j - 1) * nv + (j - 1))? = -wj.dot(&big_f);
        let mut i = *at(&model.parents, j)?;
        while i > 0 {
            let [si, wi] = *at(&data.os, i)?;
            // Row j, column i (i ⪯ j): −Fⱼ · wᵢ; row i, column j (j below i): Sᵢ · hⱼ.
            *at_mut(jac, (i - 1) * nv + (j - 1))? = -wi.dot(&big_f);
            *at_mut(jac, (j - 1) * nv + (i - 1))? = si.dot(&hj);
            i = *at(&model.parents, i)?;
        }
        *at_mut(&mut data.hg, j)? = [big_f, hj];
        let parent = *at(&model.parents, j)?;
        if parent > 0 {
            let yp = at_mut(&mut data.oycrb, parent)?;
            *yp = yp.add(&ic);
        }
    }
    Ok(())
}
