//! Per-joint transmission parameters shared by the nonlinear-flexibility laws (Sect. 4 of
//! 000_daacad520e10b47d.txt, model (22–23): one motor per joint) and the antagonistic VSA
//! laws (Sect. 5, model (31–33): two motors per joint through the same characteristic).
//!
//! [`TransmissionJoints`]`<M>` holds, for n joints driven by M motors each, one
//! characteristic τ_e per joint, the motor inertias B > 0 and motor damping D_θ ≥ 0 per
//! motor (M·n entries, **motor-major**: motor i of joint j at i·n + j, DESIGN §6) and the
//! link damping D_q ≥ 0 per joint (n). [`NonlinearJoints`] is M = 1, [`VsaJoints`] M = 2.

use alloc::vec;
use alloc::vec::Vec;

use alloc::sync::Arc;

use nalgebra::DVector;

use crate::check::{check_params, getters};
use crate::error::{CtrlError, Result};
use crate::transmission::Transmission;

/// A per-joint flexibility characteristic τ_e(φ) shared between controllers and plants
/// (eqs. (22–23), (29), (31–33) of 000_daacad520e10b47d.txt). Build with
/// `Arc::new(Cubic::new(k, kc)?)`.
pub type SharedTransmission = Arc<dyn Transmission + Send + Sync>;

/// Parameters of n joints with M motors each acting through one characteristic per joint
/// (module docs): [`NonlinearJoints`] (M = 1, model (22–23)) and [`VsaJoints`] (M = 2,
/// model (31–33)) of 000_daacad520e10b47d.txt.
#[derive(Clone)]
pub struct TransmissionJoints<const M: usize> {
    pub(crate) transmissions: Vec<SharedTransmission>,
    pub(crate) b: DVector<f64>,
    pub(crate) d_q: DVector<f64>,
    pub(crate) d_theta: DVector<f64>,
}

/// n joints with nonlinear flexibility, one motor each (model (22–23) of
/// 000_daacad520e10b47d.txt, n-DoF, all diagonal): a characteristic τ_e,j, the motor inertia
/// B_j > 0 and the viscous coefficients D_q,j, D_θ,j ≥ 0.
pub type NonlinearJoints = TransmissionJoints<1>;

/// n variable-stiffness antagonistic joints (model (31–33) of 000_daacad520e10b47d.txt,
/// n-DoF): one characteristic τ_e per joint shared by its two motors, B > 0 and D_θ ≥ 0 per
/// motor (2n, first motors then second motors), D_q ≥ 0 per joint (n).
pub type VsaJoints = TransmissionJoints<2>;

impl<const M: usize> core::fmt::Debug for TransmissionJoints<M> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let name = if M == 1 {
            "NonlinearJoints"
        } else {
            "VsaJoints"
        };
        f.debug_struct(name)
            .field(
                "transmissions",
                &self
                    .transmissions
                    .iter()
                    .map(|t| t.name())
                    .collect::<Vec<_>>(),
            )
            .field("b", &self.b.as_slice())
            .field("d_q", &self.d_q.as_slice())
            .field("d_theta", &self.d_theta.as_slice())
            .finish()
    }
}

impl<const M: usize> TransmissionJoints<M> {
    /// n joints from one characteristic per joint, `b` and `d_theta` per motor (M·n,
    /// motor-major) and `d_q` per joint (n).
    ///
    /// # Errors
    /// [`crate::CtrlError::DimensionMismatch`] for wrong lengths,
    /// [`crate::CtrlError::InvalidParameter`] unless B > 0 and D ≥ 0, all finite.
    pub fn new(
        transmissions: Vec<SharedTransmission>,
        b: &[f64],
        d_q: &[f64],
        d_theta: &[f64],
    ) -> Result<Self> {
        let n = transmissions.len();
        check_params("B", b, M * n, true)?;
        check_params("D_q", d_q, n, false)?;
        check_params("D_theta", d_theta, M * n, false)?;
        Ok(Self {
            transmissions,
            b: DVector::from_column_slice(b),
            d_q: DVector::from_column_slice(d_q),
            d_theta: DVector::from_column_slice(d_theta),
        })
    }

    /// `n` identical joints: the same characteristic, B and D_θ for every motor, D_q for
    /// every joint (the symmetric set-up of (31–33) when M = 2).
    ///
    /// # Errors
    /// As [`TransmissionJoints::new`].
    pub fn uniform<T: Transmission + Send + Sync + 'static>(
        n: usize,
        transmission: T,
        b: f64,
        d_q: f64,
        d_theta: f64,
    ) -> Result<Self> {
        let t: SharedTransmission = Arc::new(transmission);
        Self::new(
            vec![t; n],
            &vec![b; M * n],
            &vec![d_q; n],
            &vec![d_theta; M * n],
        )
    }

    /// Number of joints n.
    #[must_use]
    pub fn len(&self) -> usize {
        self.transmissions.len()
    }

    /// Whether there are no joints.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.transmissions.is_empty()
    }

    /// The characteristic of joint `j`, or a `DimensionMismatch` instead of a panic.
    pub(crate) fn transmission(&self, j: usize) -> Result<&SharedTransmission> {
        self.transmissions
            .get(j)
            .ok_or(CtrlError::DimensionMismatch {
                what: "transmissions",
                expected: j + 1,
                got: self.transmissions.len(),
            })
    }

    /// Motors per joint, M.
    #[must_use]
    pub fn motors(&self) -> usize {
        M
    }

    getters! {
        /// The characteristics τ_e,j (n).
        #[must_use] pub fn transmissions -> [SharedTransmission] = transmissions;
        /// Motor inertias B (M·n, motor-major).
        #[must_use] pub fn motor_inertia -> DVector<f64> = b;
        /// Link damping D_q (n).
        #[must_use] pub fn link_damping -> DVector<f64> = d_q;
        /// Motor damping D_θ (M·n, motor-major).
        #[must_use] pub fn motor_damping -> DVector<f64> = d_theta;
    }
}
