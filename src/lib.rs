//! # flexjoint
//!
//! Real-time dynamics and control for robots with elastic and variable-stiffness joints.
//! This facade crate re-exports the three crates of the workspace:
//!
//! - [`flex_dyn`] (also as [`dynamics`]): rigid-body model and algorithms — URDF loading,
//!   RNEA and its time derivatives, CRBA + Cholesky, gravity, forward kinematics/dynamics;
//! - [`flex_ctrl`] (also as [`control`]): controllers for elastic and variable-stiffness joints;
//! - [`flex_sim`] (also as [`sim`]): plants, RK4 integration, the papers' scenarios, MCAP
//!   logging (feature `sim`);
//! - [`nalgebra`] (also as [`na`]): the linear-algebra crate of the laws' `&DVector<f64>`
//!   outputs, re-exported so that applications name those types without pinning a version
//!   (or use the laws' `compute_into(…, &mut [f64])` and never touch it).
//!
//! ## Features
//!
//! All are on by default. With `default-features = false` the crate is dynamics + control
//! only: flex-dyn and flex-ctrl (with their own default features, so URDF and drive-file
//! loading stay), nalgebra, and no simulator, MCAP or command-line dependencies.
//!
//! | feature | enables |
//! | --- | --- |
//! | `sim` | [`flex_sim`] / [`sim`]: plants, RK4, scenarios, Setup files, in-memory sinks |
//! | `mcap` | `sim` + flex-sim's MCAP writer and readers (`sim::McapSink`, `sim::read_mcap`) |
//! | `cli` | `sim` + flex-sim's `cli` feature (clap, ctrlc: the `flex-sim` command's dependencies) |
//!
//! flex-dyn and flex-ctrl themselves build as `#![no_std]` + `alloc` without their default
//! features (depend on them directly for that):
//!
//! | crate | feature | enables |
//! | --- | --- | --- |
//! | flex-dyn | `std` | the standard library (otherwise `no_std`, math from libm) |
//! | flex-dyn | `urdf` | `std` + `Model::from_urdf_str`/`from_urdf_file` and `samples::ur5`, `panda`, `panda_arm`, `baxter` |
//! | flex-ctrl | `std` | the standard library, and flex-dyn's `std` |
//! | flex-ctrl | `toml` | `std` + drive files: `ElasticDrives::from_toml_str`/`from_toml_file` |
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
#[cfg(feature = "sim")]
pub use flex_sim;
#[cfg(feature = "sim")]
pub use flex_sim as sim;
pub use nalgebra;
pub use nalgebra as na;

// The README's examples compile and run as doc tests.
#[doc = include_str!("../README.md")]
#[cfg(all(doctest, feature = "mcap"))]
pub struct ReadmeDoctests;
