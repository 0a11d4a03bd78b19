//! Spatial algebra on fixed-size nalgebra types (no heap, no panics).
//!
//! Conventions follow Pinocchio: a [`Motion`] (twist) and a [`Force`] (wrench) are pairs of
//! 3-vectors expressed in some frame and at that frame's origin; an [`Se3`] `aMb` maps
//! coordinates of frame *b* into frame *a* (`p_a = R p_b + t`). A spatial [`Inertia`] is stored
//! as (mass, centre of mass, rotational inertia about the centre of mass), all in the body frame.

#[cfg(not(feature = "std"))]
use num_traits::Float;

use nalgebra::{Matrix3, Vector3};

/// 3-vector of `f64`.
pub type Vec3 = Vector3<f64>;
/// 3×3 matrix of `f64`.
pub type Mat3 = Matrix3<f64>;

/// A spatial motion vector (twist, or its time derivatives): angular and linear parts at the
/// frame origin.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion {
    /// Angular part ω [rad/s].
    pub angular: Vec3,
    /// Linear part v of the frame origin [m/s].
    pub linear: Vec3,
}

/// A spatial force vector (wrench, or its time derivatives): force and moment at the frame origin.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Force {
    /// Moment n about the frame origin [N·m].
    pub angular: Vec3,
    /// Force f \[N\].
    pub linear: Vec3,
}

impl Motion {
    /// The zero motion.
    pub const ZERO: Motion = Motion {
        angular: Vector3::new(0.0, 0.0, 0.0),
        linear: Vector3::new(0.0, 0.0, 0.0),
    };

    /// A motion from its angular and linear parts.
    #[inline]
    pub fn new(angular: Vec3, linear: Vec3) -> Self {
        Self { angular, linear }
    }

    /// Spatial cross product `self × m` (motion on motion, Featherstone's `crm`).
    #[inline]
    pub fn cross(&self, m: &Motion) -> Motion {
        Motion {
            angular: self.angular.cross(&m.angular),
            linear: self.angular.cross(&m.linear) + self.linear.cross(&m.angular),
        }
    }

    /// Spatial cross product `self ×* f` (motion on force, Featherstone's `crf`).
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            angular: self.angular.cross(&f.angular) + self.linear.cross(&f.linear),
            linear: self.angular.cross(&f.linear),
        }
    }

    /// `self + s·m`.
    #[inline]
    pub fn add_scaled(&self, s: f64, m: &Motion) -> Motion {
        Motion {
            angular: self.angular + m.angular * s,
            linear: self.linear + m.linear * s,
        }
    }

    /// Scaled copy `s·self`.
    #[inline]
    pub fn scale(&self, s: f64) -> Motion {
        Motion {
            angular: self.angular * s,
            linear: self.linear * s,
        }
    }

    /// Sum of two motions.
    #[inline]
    pub fn add(&self, m: &Motion) -> Motion {
        Motion {
            angular: self.angular + m.angular,
            linear: self.linear + m.linear,
        }
    }

    /// Difference of two motions.
    #[inline]
    pub fn sub(&self, m: &Motion) -> Motion {
        Motion {
            angular: self.angular - m.angular,
            linear: self.linear - m.linear,
        }
    }

    /// Scalar product with a force (power): `ω·n + v·f`.
    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.angular.dot(&f.angular) + self.linear.dot(&f.linear)
    }
}

impl Force {
    /// The zero force.
    pub const ZERO: Force = Force {
        angular: Vector3::new(0.0, 0.0, 0.0),
        linear: Vector3::new(0.0, 0.0, 0.0),
    };

    /// A force from its moment and linear parts.
    #[inline]
    pub fn new(angular: Vec3, linear: Vec3) -> Self {
        Self { angular, linear }
    }

    /// In-place sum `self += f`.
    #[inline]
    pub fn add_assign(&mut self, f: &Force) {
        self.angular += f.angular;
        self.linear += f.linear;
    }

    /// Sum of two forces.
    #[inline]
    pub fn add(&self, f: &Force) -> Force {
        Force {
            angular: self.angular + f.angular,
            linear: self.linear + f.linear,
        }
    }

    /// `self + s·f`.
    #[inline]
    pub fn add_scaled(&self, s: f64, f: &Force) -> Force {
        Force {
            angular: self.angular + f.angular * s,
            linear: self.linear + f.linear * s,
        }
    }

    /// Scaled copy `s·self`.
    #[inline]
    pub fn scale(&self, s: f64) -> Force {
        Force {
            angular: self.angular * s,
            linear: self.linear * s,
        }
    }
}

/// A rigid transform `aMb` (rotation and translation of frame *b* expressed in frame *a*).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Se3 {
    /// Rotation `aRb`.
    pub rotation: Mat3,
    /// Position of *b*'s origin in *a* \[m\].
    pub translation: Vec3,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Se3 {
    /// The identity transform.
    pub const IDENTITY: Se3 = Se3 {
        rotation: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        translation: Vector3::new(0.0, 0.0, 0.0),
    };

    /// A transform from a rotation and a translation.
    #[inline]
    pub fn new(rotation: Mat3, translation: Vec3) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// The transform of a URDF `<origin xyz rpy>`: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        let [r, p, y] = rpy;
        let (sr, cr) = r.sin_cos();
        let (sp, cp) = p.sin_cos();
        let (sy, cy) = y.sin_cos();
        let rotation = Matrix3::new(
            cy * cp,
            cy * sp * sr - sy * cr,
            cy * sp * cr + sy * sr,
            sy * cp,
            sy * sp * sr + cy * cr,
            sy * sp * cr - cy * sr,
            -sp,
            cp * sr,
            cp * cr,
        );
        Self {
            rotation,
            translation: Vector3::new(xyz[0], xyz[1], xyz[2]),
        }
    }

    /// Composition `self * other` (`aMb * bMc = aMc`).
    #[inline]
    pub fn compose(&self, other: &Se3) -> Se3 {
        Se3 {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    /// The inverse transform `bMa`.
    #[inline]
    pub fn inverse(&self) -> Se3 {
        let rt = self.rotation.transpose();
        Se3 {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }

    /// Transform a point from *b* to *a* coordinates.
    #[inline]
    pub fn act_point(&self, p: &Vec3) -> Vec3 {
        self.rotation * p + self.translation
    }

    /// Motion expressed in *b* → the same motion expressed in *a*.
    #[inline]
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let angular = self.rotation * m.angular;
        Motion {
            angular,
            linear: self.rotation * m.linear + self.translation.cross(&angular),
        }
    }

    /// Motion expressed in *a* → the same motion expressed in *b*.
    #[inline]
    pub fn act_inv_motion(&self, m: &Motion) -> Motion {
        let rt = self.rotation.transpose();
        Motion {
            angular: rt * m.angular,
            linear: rt * (m.linear - self.translation.cross(&m.angular)),
        }
    }

    /// Force expressed in *b* → the same force expressed in *a*.
    #[inline]
    pub fn act_force(&self, f: &Force) -> Force {
        let linear = self.rotation * f.linear;
        Force {
            angular: self.rotation * f.angular + self.translation.cross(&linear),
            linear,
        }
    }

    /// Force expressed in *a* → the same force expressed in *b*.
    #[inline]
    pub fn act_inv_force(&self, f: &Force) -> Force {
        let rt = self.rotation.transpose();
        Force {
            angular: rt * (f.angular - self.translation.cross(&f.linear)),
            linear: rt * f.linear,
        }
    }

    /// Inertia expressed in *b* → the same inertia expressed in *a*.
    #[inline]
    pub fn act_inertia(&self, i: &Inertia) -> Inertia {
        Inertia {
            mass: i.mass,
            com: self.rotation * i.com + self.translation,
            inertia_com: self.rotation * i.inertia_com * self.rotation.transpose(),
        }
    }
}

/// Rotation by `angle` about the unit vector `axis` (Rodrigues' formula), from `sin`/`cos`.
#[inline]
pub fn axis_rotation(axis: &Vec3, sin: f64, cos: f64) -> Mat3 {
    let (x, y, z) = (axis.x, axis.y, axis.z);
    let c1 = 1.0 - cos;
    Matrix3::new(
        cos + x * x * c1,
        x * y * c1 - z * sin,
        x * z * c1 + y * sin,
        y * x * c1 + z * sin,
        cos + y * y * c1,
        y * z * c1 - x * sin,
        z * x * c1 - y * sin,
        z * y * c1 + x * sin,
        cos + z * z * c1,
    )
}

/// A rigid body's spatial inertia: mass, centre of mass and rotational inertia about the
/// centre of mass, all expressed in the body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass in the body frame \[m\].
    pub com: Vec3,
    /// Rotational inertia about the centre of mass, body axes [kg·m²].
    pub inertia_com: Mat3,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::ZERO
    }
}

impl Inertia {
    /// The inertia of nothing (massless body).
    pub const ZERO: Inertia = Inertia {
        mass: 0.0,
        com: Vector3::new(0.0, 0.0, 0.0),
        inertia_com: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// A spatial inertia from mass, centre of mass and rotational inertia about the centre of mass.
    pub fn new(mass: f64, com: Vec3, inertia_com: Mat3) -> Self {
        Self {
            mass,
            com,
            inertia_com,
        }
    }

    /// Momentum `I·m` of a body moving with twist `m` (both in the body frame).
    #[inline]
    pub fn mul_motion(&self, m: &Motion) -> Force {
        let linear = (m.linear - self.com.cross(&m.angular)) * self.mass;
        Force {
            angular: self.inertia_com * m.angular + self.com.cross(&linear),
            linear,
        }
    }

    /// Combined inertia of two bodies expressed in the same frame (parallel-axis theorem).
    pub fn add(&self, other: &Inertia) -> Inertia {
        let mass = self.mass + other.mass;
        if mass <= 0.0 {
            return Inertia {
                mass: 0.0,
                com: Vec3::zeros(),
                inertia_com: self.inertia_com + other.inertia_com,
            };
        }
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        let shift = |i: &Inertia| {
            let d = i.com - com;
            (Mat3::identity() * d.norm_squared() - d * d.transpose()) * i.mass
        };
        Inertia {
            mass,
            com,
            inertia_com: self.inertia_com + other.inertia_com + shift(self) + shift(other),
        }
    }

    /// Rotational inertia about the frame origin: `I_c + m (|c|² E − c cᵀ)`.
    pub fn inertia_origin(&self) -> Mat3 {
        self.inertia_com
            + (Mat3::identity() * self.com.norm_squared() - self.com * self.com.transpose())
                * self.mass
    }
}
