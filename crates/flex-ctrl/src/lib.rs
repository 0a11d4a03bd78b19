//! flex-ctrl: controllers for robots with elastic and variable-stiffness joints
//! (DESIGN §4; equations of `000_daacad520e10b47d.txt` unless another seed is named).

pub mod antagonistic;
pub mod drives;
pub mod elastic;
pub mod error;
pub mod jet;
pub mod linalg;
pub mod regulation;
pub mod tracking;
pub mod transmission;
pub mod vsa_device;

pub use antagonistic::{
    AntagonisticNewton, AntagonisticSolution, Mat2, NewtonOptions, antagonistic_matrix,
    antagonistic_rates, antagonistic_rates_at, antagonistic_residual, solve_antagonistic,
    solve_antagonistic_with,
};
pub use drives::ElasticDrives;
pub use elastic::{CancellingPd, ElasticState, GravityCancellation, PdGains};
pub use error::{CtrlError, Result};
pub use jet::{Jet, Real};
pub use regulation::{
    MotorPd, PdConstantGravity, PdOnlineGravity, PdQuasiStatic, QuasiStaticOptions,
};
pub use tracking::{
    FeedbackLinearization, Feedforward, FeedforwardOutput, FlGains, LinearTracking, Reference,
};
pub use transmission::{
    Characteristic, Cubic, Linear, Transmission, TransmissionEval, VsaII, newton_deformation,
    solve_deformation,
};
pub use vsa_device::{
    AntagonisticDevice, DeviceEval, DeviceFunctions, MiglioreQuadratic, PalliExponential,
    VsaCubicPolynomial,
};
