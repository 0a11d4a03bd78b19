//! # flexjoint
//!
//! Real-time dynamics and control for robots with elastic and variable-stiffness joints.
//! This facade crate re-exports the three crates of the workspace:
//!
//! - [`flex_dyn`] (also as [`dynamics`]): rigid-body model and algorithms — URDF loading,
//!   RNEA and its time derivatives, CRBA + Cholesky, gravity, forward kinematics/dynamics;
//! - [`flex_ctrl`] (also as [`control`]): controllers for elastic and variable-stiffness joints;
//! - [`flex_sim`] (also as [`sim`]): plants, RK4 integration, the papers' scenarios, MCAP logging;
//! - [`nalgebra`] (also as [`na`]): the linear-algebra crate of the laws' `&DVector<f64>`
//!   outputs, re-exported so that applications name those types without pinning a version
//!   (or use the laws' `compute_into(…, &mut [f64])` and never touch it).
//!
//! ```
//! use flexjoint::dynamics::{samples, Data};
//! let model = samples::planar_two_link();
//! let mut data = Data::new(&model);
//! let g = flexjoint::dynamics::gravity(&model, &mut data, &[0.3, -0.2]).unwrap();
//! assert_eq!(g.len(), 2);
//! ```

pub use flex_ctrl;
pub use flex_ctrl as control;
pub use flex_dyn;
pub use flex_dyn as dynamics;
pub use flex_sim;
pub use flex_sim as sim;
pub use nalgebra;
pub use nalgebra as na;

// The README's examples compile and run as doc tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
