//! Per-joint drive parameters of a robot with elastic joints (model (1–2) of
//! 000_daacad520e10b47d.txt): motor inertia B, joint stiffness K, link and motor viscous
//! damping D_q, D_θ — all diagonal, one value per joint.
//!
//! From code ([`ElasticDrives::new`], [`ElasticDrives::uniform`]) or from a small TOML file
//! kept beside a URDF ([`ElasticDrives::from_toml_str`]):
//!
//! ```toml
//! # panda_drives.toml — SI: kg·m², N·m/rad, N·m·s/rad
//! [default]                 # applies to every joint not listed below
//! motor_inertia = 0.5       # B
//! stiffness = 5000.0        # K
//! link_damping = 0.0        # D_q   (optional, default 0)
//! motor_damping = 0.0       # D_θ   (optional, default 0)
//!
//! [joints.panda_joint7]     # per-joint overrides, by URDF joint name
//! stiffness = 2000.0
//! ```
//!
//! Validation: B > 0, K > 0, D ≥ 0, all finite, one value per joint; unknown keys and
//! unknown joint names are errors.

use std::collections::BTreeMap;

use flex_dyn::Model;
use nalgebra::DVector;
use serde::Deserialize;

use crate::check::{check_params, check_size, getters};
use crate::error::{CtrlError, Result};

/// Diagonal drive parameters of an n-joint elastic robot, eqs. (1–2) of
/// 000_daacad520e10b47d.txt.
#[derive(Debug, Clone, PartialEq)]
pub struct ElasticDrives {
    b: DVector<f64>,
    k: DVector<f64>,
    d_q: DVector<f64>,
    d_theta: DVector<f64>,
}

#[derive(Debug, Deserialize, Default, Clone, Copy)]
#[serde(deny_unknown_fields)]
struct DriveEntry {
    motor_inertia: Option<f64>,
    stiffness: Option<f64>,
    link_damping: Option<f64>,
    motor_damping: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DriveFile {
    #[serde(default)]
    default: DriveEntry,
    #[serde(default)]
    joints: BTreeMap<String, DriveEntry>,
}

impl ElasticDrives {
    /// Drives from per-joint values: motor inertias `b` (B > 0), stiffnesses `k` (K > 0), link
    /// damping `d_q` and motor damping `d_theta` (≥ 0). All of the same length.
    pub fn new(b: &[f64], k: &[f64], d_q: &[f64], d_theta: &[f64]) -> Result<Self> {
        let n = b.len();
        check_params("B", b, n, true)?;
        check_params("K", k, n, true)?;
        check_params("D_q", d_q, n, false)?;
        check_params("D_theta", d_theta, n, false)?;
        Ok(Self {
            b: DVector::from_column_slice(b),
            k: DVector::from_column_slice(k),
            d_q: DVector::from_column_slice(d_q),
            d_theta: DVector::from_column_slice(d_theta),
        })
    }

    /// The same drive on each of `n` joints.
    pub fn uniform(n: usize, b: f64, k: f64, d_q: f64, d_theta: f64) -> Result<Self> {
        Self::new(&vec![b; n], &vec![k; n], &vec![d_q; n], &vec![d_theta; n])
    }

    /// Drives for `model` from TOML text (format in the module docs).
    pub fn from_toml_str(text: &str, model: &Model) -> Result<Self> {
        let file: DriveFile = toml::from_str(text).map_err(|e| CtrlError::InvalidParameter {
            what: format!("drive file: {}", e.message()),
            value: f64::NAN,
            reason: "cannot parse TOML drive file",
        })?;
        let names = model.joint_names();
        if let Some(unknown) = file.joints.keys().find(|k| !names.contains(k)) {
            return Err(CtrlError::InvalidParameter {
                what: format!("drive file: joint `{unknown}`"),
                value: f64::NAN,
                reason: "no joint of that name in the model",
            });
        }
        let n = names.len();
        let (mut b, mut k, mut dq, mut dth) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for (i, name) in names.iter().enumerate() {
            let own = file.joints.get(name).copied().unwrap_or_default();
            let d = file.default;
            let missing = |what: &str| CtrlError::InvalidParameter {
                what: format!("drive file: {what} of joint `{name}`"),
                value: f64::NAN,
                reason: "missing (give it under [default] or [joints.NAME])",
            };
            let (Some(bi), Some(ki), Some(di), Some(ti)) =
                (b.get_mut(i), k.get_mut(i), dq.get_mut(i), dth.get_mut(i))
            else {
                continue;
            };
            *bi = own
                .motor_inertia
                .or(d.motor_inertia)
                .ok_or_else(|| missing("motor_inertia"))?;
            *ki = own
                .stiffness
                .or(d.stiffness)
                .ok_or_else(|| missing("stiffness"))?;
            *di = own.link_damping.or(d.link_damping).unwrap_or(0.0);
            *ti = own.motor_damping.or(d.motor_damping).unwrap_or(0.0);
        }
        Self::new(&b, &k, &dq, &dth)
    }

    /// Drives for `model` from a TOML file (format in the module docs).
    pub fn from_toml_file(path: impl AsRef<std::path::Path>, model: &Model) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| CtrlError::InvalidParameter {
            what: format!("drive file {}: {e}", path.display()),
            value: f64::NAN,
            reason: "cannot read drive file",
        })?;
        Self::from_toml_str(&text, model)
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.b.len()
    }

    /// Whether there are no joints.
    pub fn is_empty(&self) -> bool {
        self.b.is_empty()
    }

    getters! {
        /// Motor inertias B (diagonal).
        pub fn motor_inertia -> DVector<f64> = b;
        /// Joint stiffnesses K (diagonal).
        pub fn stiffness -> DVector<f64> = k;
        /// Link-side viscous damping D_q (diagonal).
        pub fn link_damping -> DVector<f64> = d_q;
        /// Motor-side viscous damping D_θ (diagonal).
        pub fn motor_damping -> DVector<f64> = d_theta;
    }

    /// Check that these drives fit `model` (one per joint).
    pub fn check_model(&self, model: &Model) -> Result<()> {
        check_size("drives", model.nv(), self.len())
    }
}
