//! The controllers of flex-ctrl as Python classes (DESIGN §4, §6).
//!
//! Each class is built once (it owns the Rust controller and its workspace) and called many
//! times. The Rust controller sits behind a `Mutex`, so an object can be shared between
//! threads (calls are serialized). `compute` converts its arguments with the helpers of
//! [`crate::convert`] (shape errors name the argument), runs the Rust law — releasing the GIL
//! when the model is large enough for that to pay (see [`crate::dynamics::DETACH_WORK`]) —
//! and returns new float64 arrays. Errors map as in [`crate::errors`].
//!
//! State arguments are always `(q, theta, dq, dtheta)` (link positions, motor positions, link
//! velocities, motor velocities). Gains and per-joint parameters accept a scalar (the same
//! value on every joint) or an `(nv,)` array.
//!
//! The classes are declared with [`law_class!`] (see [`crate::wrapped`]); those with a
//! constructor that several classes share with `controller_class!`, and the motor-PD
//! baselines with `motor_pd_class!`.

use flex_ctrl::{
    AntagonisticConstantCancellation, CancellingPd, ConstantAntagonisticDrives, ConstantGain,
    CtrlError, DirectStiffness, ElasticDrives, FeedbackLinearization, Feedforward, FlGains,
    GravityCancellation, JointSample, LinearTracking, MotorPd, NonlinearCancellation,
    NonlinearJoints, PdConstantGravity, PdGains, PdOnlineGravity, PdQuasiStatic,
    QuasiStaticOptions, SharedTransmission, StiffnessDynamics, VariableStiffnessFl, VsCommand,
    VsFeedforward, VsGains, VsReference, VsState, VsaCancellation, VsaJoints,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::convert::{
    Array, Matrix, Pair, Triple, Tuple, array1, array2, row_major, scalar, scalar_or_vector,
    vector, vector_any_len,
};
use crate::dynamics::PyModel;
use crate::errors::{OrRaise, read_file};
use crate::transmissions::per_joint_transmissions;
use crate::wrapped::{LawCalls, ReferenceIn, StateIn, WrappedLaw, copy, law_class, lock};

/// A copy of the Rust model (a law owns its model).
fn model_of(model: &Bound<'_, PyModel>) -> flex_dyn::Model {
    (**model.get().model()).clone()
}

/// The model (a copy) and the drives of an elastic-joint law; `ValueError` naming `drives`
/// unless there is one drive per joint.
fn model_and_drives<'a>(
    py: Python<'_>,
    model: &Bound<'_, PyModel>,
    drives: &'a Bound<'_, PyElasticDrives>,
) -> PyResult<(flex_dyn::Model, &'a ElasticDrives)> {
    let m = model_of(model);
    let drives = drives.get().inner();
    if drives.len() != m.nv() {
        return Err(CtrlError::DimensionMismatch {
            what: "drives",
            expected: m.nv(),
            got: drives.len(),
        })
        .or_raise(py);
    }
    Ok((m, drives))
}

fn pd_gains(
    py: Python<'_>,
    kp: &Bound<'_, PyAny>,
    kd: &Bound<'_, PyAny>,
    n: usize,
) -> PyResult<PdGains> {
    let kp = scalar_or_vector(kp, "kp", n)?;
    let kd = scalar_or_vector(kd, "kd", n)?;
    PdGains::new(&kp, &kd).or_raise(py)
}

fn optional_param(obj: Option<&Bound<'_, PyAny>>, what: &str, n: usize) -> PyResult<Vec<f64>> {
    match obj {
        Some(obj) => scalar_or_vector(obj, what, n),
        None => Ok(vec![0.0; n]),
    }
}

/// The drive parameters `b` (`motors`·n entries), `d_q` (n) and `d_theta` (`motors`·n) of the
/// laws with `motors` motors per joint; the damping defaults to 0.
fn drive_params(
    b: &Bound<'_, PyAny>,
    [d_q, d_theta]: [Option<&Bound<'_, PyAny>>; 2],
    n: usize,
    motors: usize,
) -> PyResult<[Vec<f64>; 3]> {
    Ok([
        scalar_or_vector(b, "b", motors * n)?,
        optional_param(d_q, "d_q", n)?,
        optional_param(d_theta, "d_theta", motors * n)?,
    ])
}

// ----- the constructors several classes share ------------------------------------------------

/// The joints of the laws for nonlinear transmissions.
trait TransmissionJoints: Sized {
    /// Motors per joint (b and d_theta have `MOTORS`·n entries).
    const MOTORS: usize;

    /// The joints from one transmission per joint and the drive parameters (b, d_q, d_theta).
    fn build(ts: Vec<SharedTransmission>, params: &[Vec<f64>; 3]) -> flex_ctrl::Result<Self>;
}

impl TransmissionJoints for NonlinearJoints {
    const MOTORS: usize = 1;

    fn build(ts: Vec<SharedTransmission>, [b, dq, dth]: &[Vec<f64>; 3]) -> flex_ctrl::Result<Self> {
        Self::new(ts, b, dq, dth)
    }
}

impl TransmissionJoints for VsaJoints {
    const MOTORS: usize = 2;

    fn build(ts: Vec<SharedTransmission>, [b, dq, dth]: &[Vec<f64>; 3]) -> flex_ctrl::Result<Self> {
        Self::new(ts, b, dq, dth)
    }
}

/// The constructor `(model, transmission, b, d_q = None, d_theta = None)`: the joints `J`
/// (one transmission per joint), then the law by `build`.
fn transmission_law<W, J, F>(
    py: Python<'_>,
    model: &Bound<'_, PyModel>,
    [transmission, b]: [&Bound<'_, PyAny>; 2],
    damping: [Option<&Bound<'_, PyAny>>; 2],
    build: F,
) -> PyResult<W>
where
    W: WrappedLaw,
    J: TransmissionJoints,
    F: FnOnce(&flex_dyn::Model, &J) -> flex_ctrl::Result<W::Law>,
{
    let m = model_of(model);
    let n = m.nv();
    let ts = per_joint_transmissions(transmission, "transmission", n)?;
    let params = drive_params(b, damping, n, J::MOTORS)?;
    let joints = J::build(ts, &params).or_raise(py)?;
    let law = build(&m, &joints).or_raise(py)?;
    Ok(W::from_law(n, J::MOTORS, law))
}

/// [`law_class!`] with one of the constructors several classes share, written as its Python
/// signature after the header (`build` is the flex-ctrl constructor):
/// - `new(model, drives) = build;`: `build(&model, &drives)`;
/// - `new(model, drives, kp, kd) = build;`: `build(&model, &drives, &gains)`;
/// - `new(model, drives, kp, kd, q_d) = build;`: `build(&model, &drives, &gains, &q_d)`,
///   optionally with more arguments with defaults, `new(model, drives, kp, kd, q_d,
///   extra: Type = default, ...) = build;` (`build` then is a closure that uses them);
/// - `new(model, drives, lam = None, gains = None) = build;`: `build(&model, &drives, &gains)`
///   with the gains of feedback linearization;
/// - `new(model, transmission, b, d_q = None, d_theta = None) = build;`:
///   `build(&model, &joints)` ([`transmission_law`]).
macro_rules! controller_class {
    // The class with the constructor `fn new(...) { ... }` an arm below wrote.
    (@new [$($head:tt)*] [$($sections:tt)*] $(#$attr:tt)* fn new $params:tt $body:tt) => {
        law_class! {
            $($head)*;
            methods {
                #[new]
                $(#$attr)*
                fn new $params -> PyResult<Self> $body
            }
            $($sections)*
        }
    };
    (
        $(#$doc:tt)* $py_ty:ident($name:literal, $law:ty);
        new(model, drives) = $build:expr;
        $($sections:tt)*
    ) => {
        controller_class! {
            @new [$(#$doc)* $py_ty($name, $law)] [$($sections)*]
            fn new(
                py: Python<'_>,
                model: &Bound<'_, PyModel>,
                drives: &Bound<'_, PyElasticDrives>,
            ) {
                let (m, drives) = model_and_drives(py, model, drives)?;
                let law = ($build)(&m, drives).or_raise(py)?;
                Ok(Self::wrap(m.nv(), law))
            }
        }
    };
    (
        $(#$doc:tt)* $py_ty:ident($name:literal, $law:ty);
        new(model, drives, kp, kd $(, $q_d:ident $(, $extra:ident: $extra_ty:ty = $default:tt)*)?)
            = $build:expr;
        $($sections:tt)*
    ) => {
        controller_class! {
            @new [$(#$doc)* $py_ty($name, $law)] [$($sections)*]
            #[pyo3(signature = (model, drives, kp, kd $(, $q_d $(, $extra = $default)*)?))]
            #[allow(clippy::too_many_arguments)]
            fn new(
                py: Python<'_>,
                model: &Bound<'_, PyModel>,
                drives: &Bound<'_, PyElasticDrives>,
                kp: &Bound<'_, PyAny>,
                kd: &Bound<'_, PyAny>,
                $($q_d: &Bound<'_, PyAny>, $($extra: $extra_ty,)*)?
            ) {
                let (m, drives) = model_and_drives(py, model, drives)?;
                let gains = pd_gains(py, kp, kd, m.nv())?;
                $(let $q_d = vector($q_d, stringify!($q_d), m.nv())?;)?
                let law = ($build)(&m, drives, &gains $(, &$q_d)?).or_raise(py)?;
                Ok(Self::wrap(m.nv(), law))
            }
        }
    };
    (
        $(#$doc:tt)* $py_ty:ident($name:literal, $law:ty);
        new(model, drives, lam = None, gains = None) = $build:expr;
        $($sections:tt)*
    ) => {
        controller_class! {
            @new [$(#$doc)* $py_ty($name, $law)] [$($sections)*]
            #[pyo3(signature = (model, drives, lam = None, gains = None))]
            fn new(
                py: Python<'_>,
                model: &Bound<'_, PyModel>,
                drives: &Bound<'_, PyElasticDrives>,
                lam: Option<f64>,
                gains: Option<&Bound<'_, PyAny>>,
            ) {
                let (m, drives) = model_and_drives(py, model, drives)?;
                let gains = fl_gains(py, m.nv(), lam, gains)?;
                let law = ($build)(&m, drives, &gains).or_raise(py)?;
                Ok(Self::wrap(m.nv(), law))
            }
        }
    };
    (
        $(#$doc:tt)* $py_ty:ident($name:literal, $law:ty);
        new(model, transmission, b, d_q = None, d_theta = None) = $build:expr;
        $($sections:tt)*
    ) => {
        controller_class! {
            @new [$(#$doc)* $py_ty($name, $law)] [$($sections)*]
            #[pyo3(signature = (model, transmission, b, d_q = None, d_theta = None))]
            fn new(
                py: Python<'_>,
                model: &Bound<'_, PyModel>,
                transmission: &Bound<'_, PyAny>,
                b: &Bound<'_, PyAny>,
                d_q: Option<&Bound<'_, PyAny>>,
                d_theta: Option<&Bound<'_, PyAny>>,
            ) {
                transmission_law(py, model, [transmission, b], [d_q, d_theta], $build)
            }
        }
    };
}

// ----- drives ------------------------------------------------------------------------------

/// Per-joint drive parameters of an elastic-joint robot, model (1-2): motor inertia B,
/// joint stiffness K, link damping D_q, motor damping D_theta.
#[pyclass(frozen, module = "flexjoint", name = "ElasticDrives")]
pub struct PyElasticDrives {
    inner: ElasticDrives,
}

impl PyElasticDrives {
    pub(crate) fn inner(&self) -> &ElasticDrives {
        &self.inner
    }
}

#[pymethods]
impl PyElasticDrives {
    /// Drives from per-joint values (each a scalar or a 1-D array; scalars are repeated to
    /// the length of the array arguments, all scalars give one joint).
    #[new]
    #[pyo3(signature = (b, k, d_q = None, d_theta = None))]
    fn new(
        py: Python<'_>,
        b: &Bound<'_, PyAny>,
        k: &Bound<'_, PyAny>,
        d_q: Option<&Bound<'_, PyAny>>,
        d_theta: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let args = [
            ("b", Some(b)),
            ("k", Some(k)),
            ("d_q", d_q),
            ("d_theta", d_theta),
        ];
        let mut n = None;
        for (what, obj) in args {
            if let Some(obj) = obj
                && scalar(obj)?.is_none()
            {
                let len = vector_any_len(obj, what)?.len();
                match n {
                    None => n = Some(len),
                    Some(m) if m != len => {
                        return Err(PyValueError::new_err(format!(
                            "{what}: expected shape ({m},), got ({len},)"
                        )));
                    }
                    Some(_) => {}
                }
            }
        }
        let n = n.unwrap_or(1);
        let [b, k, d_q, d_theta] = [
            scalar_or_vector(b, "b", n)?,
            scalar_or_vector(k, "k", n)?,
            optional_param(d_q, "d_q", n)?,
            optional_param(d_theta, "d_theta", n)?,
        ];
        ElasticDrives::new(&b, &k, &d_q, &d_theta)
            .map(|inner| Self { inner })
            .or_raise(py)
    }

    /// The same drive on each of `n` joints.
    #[staticmethod]
    #[pyo3(signature = (n, b, k, d_q = 0.0, d_theta = 0.0))]
    fn uniform(py: Python<'_>, n: usize, b: f64, k: f64, d_q: f64, d_theta: f64) -> PyResult<Self> {
        ElasticDrives::uniform(n, b, k, d_q, d_theta)
            .map(|inner| Self { inner })
            .or_raise(py)
    }

    /// Drives for `model` from a TOML drive file ([default] and [joints.NAME] tables).
    #[staticmethod]
    fn from_toml(
        py: Python<'_>,
        path: std::path::PathBuf,
        model: &Bound<'_, PyModel>,
    ) -> PyResult<Self> {
        let text = read_file(&path)?;
        Self::from_toml_string(py, &text, model)
    }

    /// Drives for `model` from TOML text (see `from_toml`).
    #[staticmethod]
    fn from_toml_string(py: Python<'_>, text: &str, model: &Bound<'_, PyModel>) -> PyResult<Self> {
        ElasticDrives::from_toml_str(text, model.get().model())
            .map(|inner| Self { inner })
            .or_raise(py)
    }

    /// Number of joints.
    #[getter]
    fn nv(&self) -> usize {
        self.inner.len()
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Motor inertias B (nv,).
    #[getter]
    fn motor_inertia<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, self.inner.motor_inertia().as_slice())
    }

    /// Joint stiffnesses K (nv,).
    #[getter]
    fn stiffness<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, self.inner.stiffness().as_slice())
    }

    /// Link damping D_q (nv,).
    #[getter]
    fn link_damping<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, self.inner.link_damping().as_slice())
    }

    /// Motor damping D_theta (nv,).
    #[getter]
    fn motor_damping<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, self.inner.motor_damping().as_slice())
    }

    fn __repr__(&self) -> String {
        let d = &self.inner;
        format!(
            "ElasticDrives(b={:?}, k={:?}, d_q={:?}, d_theta={:?})",
            d.motor_inertia().as_slice(),
            d.stiffness().as_slice(),
            d.link_damping().as_slice(),
            d.motor_damping().as_slice()
        )
    }
}

// ----- elastic joints ---------------------------------------------------------------------

controller_class! {
    /// Dynamic gravity cancellation tau = tau_g + tau0, tau_g of eq. (13).
    PyGravityCancellation("GravityCancellation", GravityCancellation);
    new(model, drives) = GravityCancellation::new;
    laws {
        /// tau = tau_g + tau0 (12) at the measured state.
        fn compute(&self, py, q, theta, dq, dtheta, tau0) -> Array {
            let s = self.state([q, theta, dq, dtheta])?;
            let tau0 = self.motor_vector(tau0, "tau0")?;
            self.step_array(py, |c| c.compute(&s.elastic(), &tau0))
        }

        /// The gravity-cancelling torque tau_g of (13) at the measured state.
        fn gravity_torque(&self, py, q, theta, dq, dtheta) -> Array {
            let s = self.state([q, theta, dq, dtheta])?;
            self.step_array(py, |c| c.gravity_torque(&s.elastic()))
        }
    }
}

controller_class! {
    /// PD regulator with dynamic gravity cancellation (19-21) (Theorem 1).
    PyCancellingPd("CancellingPd", CancellingPd);
    new(model, drives, kp, kd, q_d) = CancellingPd::new;
    laws {
        /// Motor torque (19) at the measured state.
        fn compute(&self, py, q, theta, dq, dtheta) -> Array {
            let s = self.state([q, theta, dq, dtheta])?;
            self.step_array(py, |c| c.compute(&s.elastic()))
        }

        /// The motor position at the closed-loop equilibrium (q = q_d).
        fn motor_equilibrium(&self, py) -> Array {
            let theta = self.call(py, 0, |c| c.motor_equilibrium().map(|v| copy(&v)))?;
            Ok(array1(py, &theta))
        }
    }
    methods {
        /// Change the set-point q_d.
        fn set_target(&self, py: Python<'_>, q_d: &Bound<'_, PyAny>) -> PyResult<()> {
            let q_d = self.joint_vector(q_d, "q_d")?;
            self.call(py, 0, |c| c.set_target(&q_d))
        }
    }
    vectors {
        /// The PD part tau0 of the last call.
        pd_torque,
        /// The gravity-cancelling part tau_g of the last call.
        gravity_torque,
    }
}

/// The motor-PD regulation baselines: `controller_class!` (the caller gives the PD
/// constructor after the header) with their common methods `compute`, `set_target` and
/// `motor_reference`.
macro_rules! motor_pd_class {
    ($(#$doc:tt)* $py_ty:ident($name:literal, $law:ty); $($rest:tt)*) => {
        controller_class! {
            $(#$doc)* $py_ty($name, $law);
            $($rest)*
            laws {
                /// Motor torque at the measured state.
                fn compute(&self, py, q, theta, dq, dtheta) -> Array {
                    let s = self.state([q, theta, dq, dtheta])?;
                    self.step_array(py, |c| c.compute(&s.elastic()))
                }
            }
            methods {
                /// Change the set-point q_d (recomputes theta_d and g(q_d)).
                fn set_target(&self, py: Python<'_>, q_d: &Bound<'_, PyAny>) -> PyResult<()> {
                    let q_d = self.joint_vector(q_d, "q_d")?;
                    self.step(py, |c| c.set_target(&q_d))
                }
            }
            vectors {
                /// The motor reference theta_d = q_d + K^-1 g(q_d).
                motor_reference,
            }
        }
    };
}

motor_pd_class! {
    /// Motor PD without gravity compensation: tau = KP (q_d - theta) - KD dtheta.
    PyMotorPd("MotorPd", MotorPd);
    new(model, drives, kp, kd, q_d) = MotorPd::new;
}

motor_pd_class! {
    /// PD with constant gravity compensation: tau = KP (theta_d - theta) - KD dtheta + g(q_d).
    PyPdConstantGravity("PdConstantGravity", PdConstantGravity);
    new(model, drives, kp, kd, q_d) = PdConstantGravity::new;
}

motor_pd_class! {
    /// PD with on-line gravity compensation: tau = KP (theta_d - theta) - KD dtheta + g(theta - K^-1 g(q_d)).
    PyPdOnlineGravity("PdOnlineGravity", PdOnlineGravity);
    new(model, drives, kp, kd, q_d) = PdOnlineGravity::new;
}

motor_pd_class! {
    /// PD with quasi-static gravity compensation: tau = KP (theta_d - theta) - KD dtheta + g(qbar(theta)), qbar by Newton with warm start.
    PyPdQuasiStatic("PdQuasiStatic", PdQuasiStatic);
    new(model, drives, kp, kd, q_d, max_iterations: usize = 50, tolerance: f64 = 1e-12) =
        |m, drives, gains, q_d| {
            let options = QuasiStaticOptions {
                max_iterations,
                tolerance,
            };
            PdQuasiStatic::with_options(m, drives, gains, q_d, options)
        };
    values {
        /// Newton iterations of the last call.
        iterations: usize,
        /// Final residual |g(qbar) + K (qbar - theta)|_inf of the last call.
        residual: f64,
    }
    vectors {
        /// qbar(theta) of the last call.
        quasi_static_position,
    }
    actions {
        /// Forget the warm start (the next call starts from theta).
        reset,
    }
}

// ----- tracking ---------------------------------------------------------------------------

fn fl_gains(
    py: Python<'_>,
    n: usize,
    lam: Option<f64>,
    gains: Option<&Bound<'_, PyAny>>,
) -> PyResult<FlGains> {
    match (lam, gains) {
        (Some(lam), None) => FlGains::from_pole(n, lam).or_raise(py),
        (None, Some(gains)) => {
            let items: Vec<Bound<'_, PyAny>> = gains
                .try_iter()
                .map_err(|_| PyTypeError::new_err("gains: expected a sequence (k0, k1, k2, k3)"))?
                .collect::<PyResult<_>>()?;
            let [k0, k1, k2, k3]: [Bound<'_, PyAny>; 4] =
                items.try_into().map_err(|v: Vec<_>| {
                    PyValueError::new_err(format!(
                        "gains: expected 4 entries (k0, k1, k2, k3), got {}",
                        v.len()
                    ))
                })?;
            let k0 = scalar_or_vector(&k0, "k0", n)?;
            let k1 = scalar_or_vector(&k1, "k1", n)?;
            let k2 = scalar_or_vector(&k2, "k2", n)?;
            let k3 = scalar_or_vector(&k3, "k3", n)?;
            FlGains::new(&k0, &k1, &k2, &k3).or_raise(py)
        }
        (None, None) => Err(PyValueError::new_err(
            "give either lam (all poles at -lam) or gains=(k0, k1, k2, k3)",
        )),
        (Some(_), Some(_)) => Err(PyValueError::new_err("give either lam or gains, not both")),
    }
}

controller_class! {
    /// Feedback linearization of the elastic-joint robot (relative degree 4).
    PyFeedbackLinearization("FeedbackLinearization", FeedbackLinearization);
    new(model, drives, lam = None, gains = None) = FeedbackLinearization::new;
    laws {
        /// The tracking torque for the reference sample (q_d ... d4q_d).
        fn compute(&self, py, q, theta, dq, dtheta, q_d, dq_d, ddq_d, d3q_d, d4q_d) -> Array {
            let s = self.state([q, theta, dq, dtheta])?;
            let r = self.reference([q_d, dq_d, ddq_d, d3q_d, d4q_d])?;
            self.step_array(py, |c| c.compute(&s.elastic(), &r.view()))
        }

        /// The inner linearizing torque making q'''' = v (no outer loop).
        fn compute_with_input(&self, py, q, theta, dq, dtheta, v) -> Array {
            let s = self.state([q, theta, dq, dtheta])?;
            let v = self.joint_vector(v, "v")?;
            self.step_array(py, |c| c.compute_with_input(&s.elastic(), &v))
        }
    }
    vectors {
        /// q'' computed from the state by the last call.
        link_acceleration,
        /// q''' computed from the state by the last call.
        link_jerk,
        /// The new input v of the last call.
        new_input,
    }
}

controller_class! {
    /// Nominal motor trajectory (tau_d, theta_d, dtheta_d) along q_d(t).
    PyFeedforward("Feedforward", Feedforward);
    new(model, drives) = Feedforward::new;
    laws {
        /// (tau_d, theta_d, dtheta_d) at one reference sample.
        fn compute(&self, py, q_d, dq_d, ddq_d, d3q_d, d4q_d) -> Triple {
            let r = self.reference([q_d, dq_d, ddq_d, d3q_d, d4q_d])?;
            let (tau, theta, dtheta) = self.step(py, |c| {
                let o = c.compute(&r.view())?;
                Ok((copy(o.tau), copy(o.theta), copy(o.dtheta)))
            })?;
            Ok((array1(py, &tau), array1(py, &theta), array1(py, &dtheta)))
        }
    }
}

controller_class! {
    /// Feedforward plus motor PD on the trajectory errors.
    PyLinearTracking("LinearTracking", LinearTracking);
    new(model, drives, kp, kd) = LinearTracking::new;
    laws {
        /// tau = tau_d + KP (theta_d - theta) + KD (dtheta_d - dtheta).
        fn compute(&self, py, q, theta, dq, dtheta, q_d, dq_d, ddq_d, d3q_d, d4q_d) -> Array {
            let s = self.state([q, theta, dq, dtheta])?;
            let r = self.reference([q_d, dq_d, ddq_d, d3q_d, d4q_d])?;
            self.step_array(py, |c| c.compute(&s.elastic(), &r.view()))
        }
    }
}

// ----- nonlinear flexibility and antagonistic joints -----------------------------------------

controller_class! {
    /// Dynamic gravity cancellation for joints with nonlinear flexibility, eq. (26) (n joints).
    PyNonlinearCancellation("NonlinearCancellation", NonlinearCancellation);
    new(model, transmission, b, d_q = None, d_theta = None) = NonlinearCancellation::new;
    laws {
        /// The motor torque tau = tau_g + alpha_g tau0 of (26) at the measured state.
        fn compute(&self, py, q, theta, dq, dtheta, tau0) -> Array {
            let s = self.state([q, theta, dq, dtheta])?;
            let tau0 = self.motor_vector(tau0, "tau0")?;
            self.step_array(py, |c| c.compute(&s.elastic(), &tau0))
        }
    }
    vectors {
        /// The target deformation phi0 of (28) of the last call.
        phi0,
        /// Its rate dphi0 of (30) of the last call.
        dphi0,
        /// The factor alpha_g = sigma(phi0) / sigma(phi) of the last call.
        alpha_g,
        /// The gravity part tau_g of the last call.
        gravity_torque,
    }
    actions {
        /// Forget the previous phi0 (warm start of the Newton solve).
        reset,
    }
}

controller_class! {
    /// Dynamic gravity cancellation for variable-stiffness antagonistic joints, law (39).
    PyVsaCancellation("VsaCancellation", VsaCancellation);
    new(model, transmission, b, d_q = None, d_theta = None) = VsaCancellation::new;
    nv {
        /// Number of joints n (the motor vectors have 2n entries).
    }
    laws {
        /// The motor torques (tau1, tau2) of (39), shape (2n,), first motors then second motors.
        fn compute(&self, py, q, theta, dq, dtheta, tau0) -> Array {
            let s = self.state([q, theta, dq, dtheta])?;
            let tau0 = self.motor_vector(tau0, "tau0")?;
            self.step_array(py, |c| c.compute(&s.antagonistic(), &tau0))
        }
    }
    vectors {
        /// The target deformations (phi10, phi20) of (40) of the last call, shape (2n,).
        phi0,
        /// Their rates of the last call, shape (2n,).
        dphi0,
        /// The device stiffness sigma_t = sigma(phi1) + sigma(phi2) per joint, shape (n,).
        device_stiffness,
    }
    values {
        /// Newton iterations per joint at the last call.
        iterations: Vec<usize>,
        /// Residual of (40) per joint at the last call.
        residuals: Vec<f64>,
        /// Mean Newton iterations per joint solve since construction.
        mean_iterations: f64,
    }
    actions {
        /// Forget the previous solutions of (40) (the branch is chosen again).
        reset,
    }
}

law_class! {
    /// Gravity cancellation for antagonistic joints of constant but different stiffness (54-56).
    PyAntagonisticConstantCancellation(
        "AntagonisticConstantCancellation",
        AntagonisticConstantCancellation
    );
    methods {
        #[new]
        #[pyo3(signature = (model, k, b, d_q = None, d_theta = None, alpha = None, weights = None))]
        #[allow(clippy::too_many_arguments)]
        fn new(
            py: Python<'_>,
            model: &Bound<'_, PyModel>,
            k: &Bound<'_, PyAny>,
            b: &Bound<'_, PyAny>,
            d_q: Option<&Bound<'_, PyAny>>,
            d_theta: Option<&Bound<'_, PyAny>>,
            alpha: Option<&Bound<'_, PyAny>>,
            weights: Option<&Bound<'_, PyAny>>,
        ) -> PyResult<Self> {
            let m = model_of(model);
            let n = m.nv();
            let k = vector_any_len(k, "k")?;
            if n == 0 || k.is_empty() || k.len() % n != 0 {
                return Err(PyValueError::new_err(format!(
                    "k: expected m*nv entries (m motors per joint, motor-major), got {} for nv = {n}",
                    k.len()
                )));
            }
            let motors = k.len() / n;
            let [b, d_q, d_theta] = drive_params(b, [d_q, d_theta], n, motors)?;
            let drives =
                ConstantAntagonisticDrives::new(motors, &k, &b, &d_q, &d_theta).or_raise(py)?;
            let law = match (alpha, weights) {
                (Some(alpha), None) => {
                    let alpha = vector(alpha, "alpha", 2 * n)?;
                    AntagonisticConstantCancellation::new(&m, &drives, &alpha)
                }
                (None, Some(w)) => {
                    let w = vector(w, "weights", motors * n)?;
                    AntagonisticConstantCancellation::with_weights(&m, &drives, &w)
                }
                _ => {
                    return Err(PyValueError::new_err(
                        "give exactly one of alpha (two motors, outputs (50)) or weights (m motors, (56))",
                    ));
                }
            }
            .or_raise(py)?;
            Ok(Self::from_law(n, motors, law))
        }

        /// Motors per joint m.
        #[getter]
        fn motors(&self) -> usize {
            self.motors
        }
    }
    nv {
        /// Number of joints n.
    }
    repr { motors }
    vectors {
        /// The gravity shares beta (m*n, motor-major): theta - theta0 = beta g(q).
        shares,
        /// The gravity part tau_g of the last call (m*n).
        gravity_torque,
    }
    laws {
        /// The motor torques tau = tau0 + tau_g of (54) (m*n, motor-major).
        fn compute(&self, py, q, theta, dq, dtheta, tau0) -> Array {
            let s = self.state([q, theta, dq, dtheta])?;
            let tau0 = self.motor_vector(tau0, "tau0")?;
            self.step_array(py, |c| c.compute(&s.antagonistic(), &tau0))
        }
    }
}

// ----- variable joint stiffness (002 slides) ---------------------------------------------------

/// The two stiffness models of the 002 slides.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Stiffness {
    /// Model 1: k = tau_k with the dynamic extension (input u_k).
    Direct(DirectStiffness),
    /// Model 2: k'' = gamma tau_k (beta = 0).
    Gain(ConstantGain),
}

impl StiffnessDynamics for Stiffness {
    fn dynamic_extension(&self) -> bool {
        match self {
            Stiffness::Direct(s) => s.dynamic_extension(),
            Stiffness::Gain(s) => s.dynamic_extension(),
        }
    }

    fn coefficients(&self, joint: usize, x: &JointSample) -> flex_ctrl::Result<(f64, f64)> {
        match self {
            Stiffness::Direct(s) => s.coefficients(joint, x),
            Stiffness::Gain(s) => s.coefficients(joint, x),
        }
    }
}

/// The constructor arguments common to the variable-stiffness laws: the model (a copy), the
/// motor inertias and the stiffness model (model 1 without `gamma`, model 2 with it).
fn vs_model(
    py: Python<'_>,
    model: &Bound<'_, PyModel>,
    motor_inertia: &Bound<'_, PyAny>,
    gamma: Option<&Bound<'_, PyAny>>,
) -> PyResult<(flex_dyn::Model, Vec<f64>, Stiffness)> {
    let m = model_of(model);
    let n = m.nv();
    let b = scalar_or_vector(motor_inertia, "motor_inertia", n)?;
    let stiffness = match gamma {
        None => Stiffness::Direct(DirectStiffness),
        Some(g) => {
            let g = scalar_or_vector(g, "gamma", n)?;
            ConstantGain::new(&g).map(Stiffness::Gain).or_raise(py)?
        }
    };
    Ok((m, b, stiffness))
}

/// The extended state (q, theta, dq, dtheta, k, dk) converted from Python.
struct VsStateIn {
    s: StateIn,
    k: Vec<f64>,
    dk: Vec<f64>,
}

impl VsStateIn {
    fn new(args: [&Bound<'_, PyAny>; 6], n: usize) -> PyResult<Self> {
        let [q, theta, dq, dtheta, k, dk] = args;
        Ok(Self {
            s: StateIn::new([q, theta, dq, dtheta], n, 1)?,
            k: vector(k, "k", n)?,
            dk: vector(dk, "dk", n)?,
        })
    }

    fn view(&self) -> VsState<'_> {
        VsState {
            q: &self.s.q,
            dq: &self.s.dq,
            theta: &self.s.theta,
            dtheta: &self.s.dtheta,
            k: &self.k,
            dk: &self.dk,
        }
    }
}

/// A reference (q_d ... d4q_d, k_d, dk_d, ddk_d) converted from Python.
struct VsReferenceIn {
    link: ReferenceIn,
    k: [Vec<f64>; 3],
}

impl VsReferenceIn {
    fn new(args: [&Bound<'_, PyAny>; 8], n: usize) -> PyResult<Self> {
        let [q_d, dq_d, ddq_d, d3q_d, d4q_d, k_d, dk_d, ddk_d] = args;
        Ok(Self {
            link: ReferenceIn::new([q_d, dq_d, ddq_d, d3q_d, d4q_d], n)?,
            k: [
                vector(k_d, "k_d", n)?,
                vector(dk_d, "dk_d", n)?,
                vector(ddk_d, "ddk_d", n)?,
            ],
        })
    }

    fn view(&self) -> VsReference<'_> {
        let [k, dk, ddk] = &self.k;
        VsReference {
            link: self.link.view(),
            k,
            dk,
            ddk,
        }
    }
}

/// (tau, stiffness input) of a variable-stiffness step, copied.
fn command(o: VsCommand<'_>) -> (Vec<f64>, Vec<f64>) {
    (copy(o.tau), copy(o.stiffness_input))
}

law_class! {
    /// Feedback linearization of a robot with variable joint stiffness (002 slides).
    PyVariableStiffnessFl("VariableStiffnessFl", VariableStiffnessFl<Stiffness>);
    methods {
        #[new]
        #[pyo3(signature = (model, motor_inertia, lam, mu, gamma = None))]
        fn new(
            py: Python<'_>,
            model: &Bound<'_, PyModel>,
            motor_inertia: &Bound<'_, PyAny>,
            lam: f64,
            mu: f64,
            gamma: Option<&Bound<'_, PyAny>>,
        ) -> PyResult<Self> {
            let (m, b, stiffness) = vs_model(py, model, motor_inertia, gamma)?;
            let gains = VsGains::from_poles(m.nv(), lam, mu).or_raise(py)?;
            let law = VariableStiffnessFl::new(&m, &b, stiffness, &gains).or_raise(py)?;
            Ok(Self::wrap(m.nv(), law))
        }

        /// True for stiffness model 1 (k = tau_k; the stiffness input is u_k = tau_k'').
        #[getter]
        fn dynamic_extension(&self) -> bool {
            lock(&self.law).stiffness_model().dynamic_extension()
        }
    }
    laws {
        /// (tau, stiffness input) of the tracking law at the extended state for the reference.
        fn compute(
            &self, py, q, theta, dq, dtheta, k, dk,
            q_d, dq_d, ddq_d, d3q_d, d4q_d, k_d, dk_d, ddk_d
        ) -> Pair {
            let x = VsStateIn::new([q, theta, dq, dtheta, k, dk], self.nv)?;
            let reference = [q_d, dq_d, ddq_d, d3q_d, d4q_d, k_d, dk_d, ddk_d];
            let r = VsReferenceIn::new(reference, self.nv)?;
            let (tau, input) = self.step(py, |c| c.compute(&x.view(), &r.view()).map(command))?;
            Ok((array1(py, &tau), array1(py, &input)))
        }

        /// (tau, stiffness input) of the inner law making q'''' = v_q, k'' = v_k.
        fn compute_with_input(&self, py, q, theta, dq, dtheta, k, dk, v_q, v_k) -> Pair {
            let x = VsStateIn::new([q, theta, dq, dtheta, k, dk], self.nv)?;
            let v_q = self.joint_vector(v_q, "v_q")?;
            let v_k = self.joint_vector(v_k, "v_k")?;
            let (tau, input) = self.step(py, |c| {
                c.compute_with_input(&x.view(), &v_q, &v_k).map(command)
            })?;
            Ok((array1(py, &tau), array1(py, &input)))
        }

        /// The decoupling matrix Q (2n, 2n) at the extended state.
        fn decoupling_matrix(&self, py, q, theta, dq, dtheta, k, dk) -> Matrix {
            let x = VsStateIn::new([q, theta, dq, dtheta, k, dk], self.nv)?;
            let qm = self.step(py, |c| c.decoupling_matrix(&x.view()).map(row_major))?;
            array2(py, 2 * self.nv, 2 * self.nv, qm)
        }
    }
}

law_class! {
    /// Dynamic inversion along (q_d(t), k_d(t)) for variable joint stiffness (002 slides).
    PyVsFeedforward("VsFeedforward", VsFeedforward<Stiffness>);
    methods {
        #[new]
        #[pyo3(signature = (model, motor_inertia, gamma = None))]
        fn new(
            py: Python<'_>,
            model: &Bound<'_, PyModel>,
            motor_inertia: &Bound<'_, PyAny>,
            gamma: Option<&Bound<'_, PyAny>>,
        ) -> PyResult<Self> {
            let (m, b, stiffness) = vs_model(py, model, motor_inertia, gamma)?;
            let law = VsFeedforward::new(&m, &b, stiffness).or_raise(py)?;
            Ok(Self::wrap(m.nv(), law))
        }
    }
    laws {
        /// (tau_d, theta_d, dtheta_d, ddtheta_d, tau_k_d, stiffness_input_d) at one sample.
        fn compute(&self, py, q_d, dq_d, ddq_d, d3q_d, d4q_d, k_d, dk_d, ddk_d) -> Tuple {
            let reference = [q_d, dq_d, ddq_d, d3q_d, d4q_d, k_d, dk_d, ddk_d];
            let r = VsReferenceIn::new(reference, self.nv)?;
            let out = self.step(py, |c| {
                let o = c.compute(&r.view())?;
                Ok([
                    copy(o.tau),
                    copy(o.theta),
                    copy(o.dtheta),
                    copy(o.ddtheta),
                    copy(o.tau_k),
                    copy(o.stiffness_input),
                ])
            })?;
            PyTuple::new(py, out.iter().map(|v| array1(py, v)))
        }
    }
}

/// Add the controller classes to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyElasticDrives>()?;
    m.add_class::<PyGravityCancellation>()?;
    m.add_class::<PyCancellingPd>()?;
    m.add_class::<PyMotorPd>()?;
    m.add_class::<PyPdConstantGravity>()?;
    m.add_class::<PyPdOnlineGravity>()?;
    m.add_class::<PyPdQuasiStatic>()?;
    m.add_class::<PyFeedbackLinearization>()?;
    m.add_class::<PyFeedforward>()?;
    m.add_class::<PyLinearTracking>()?;
    m.add_class::<PyNonlinearCancellation>()?;
    m.add_class::<PyVsaCancellation>()?;
    m.add_class::<PyAntagonisticConstantCancellation>()?;
    m.add_class::<PyVariableStiffnessFl>()?;
    m.add_class::<PyVsFeedforward>()?;
    Ok(())
}
