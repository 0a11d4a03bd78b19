//! flex-ctrl: controllers for robots with elastic and variable-stiffness joints
//! (DESIGN §4; equations of `000_daacad520e10b47d.txt` unless another seed is named).

pub mod antagonistic;
pub mod antagonistic_control;
pub mod drives;
pub mod elastic;
pub mod error;
pub mod jet;
pub mod linalg;
pub mod nonlinear;
pub mod regulation;
pub mod tracking;
pub mod transmission;
pub mod variable_stiffness;
pub mod vsa_device;

pub use antagonistic::{
    AntagonisticNewton, AntagonisticSolution, Mat2, NewtonOptions, antagonistic_matrix,
    antagonistic_rates, antagonistic_rates_at, antagonistic_residual, solve_antagonistic,
    solve_antagonistic_with,
};
pub use antagonistic_control::{
    AntagonisticConstantCancellation, AntagonisticState, ConstantAntagonisticDrives,
    VsaCancellation, VsaJoints,
};
pub use drives::ElasticDrives;
pub use elastic::{CancellingPd, ElasticState, GravityCancellation, PdGains};
pub use error::{CtrlError, Result};
pub use jet::{Jet, Real};
pub use nonlinear::{NonlinearCancellation, NonlinearJoints, SharedTransmission};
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
pub use variable_stiffness::{
    AntagonisticFl, ConstantGain, DeviceJointAffine, DirectStiffness, DynamicExtension,
    JointSample, LinearDeviceStiffness, PsCommand, PsState, StiffnessDynamics, StiffnessFn,
    VariableStiffnessFl, VsCommand, VsFeedforward, VsFeedforwardOutput, VsGains, VsReference,
    VsState,
};
pub use vsa_device::{
    AntagonisticDevice, DeviceEval, DeviceFunctions, MiglioreQuadratic, PalliExponential,
    VsaCubicPolynomial,
};
