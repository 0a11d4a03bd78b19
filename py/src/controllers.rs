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

use std::sync::{Mutex, MutexGuard, PoisonError};

use flex_ctrl::{
    AntagonisticConstantCancellation, AntagonisticState, CancellingPd, ConstantAntagonisticDrives,
    ConstantGain, CtrlError, DirectStiffness, ElasticDrives, ElasticState, FeedbackLinearization,
    Feedforward, FlGains, GravityCancellation, JointSample, LinearTracking, MotorPd,
    NonlinearCancellation, NonlinearJoints, PdConstantGravity, PdGains, PdOnlineGravity,
    PdQuasiStatic, QuasiStaticOptions, Reference, StiffnessDynamics, VariableStiffnessFl,
    VsFeedforward, VsGains, VsReference, VsState, VsaCancellation, VsaJoints,
};
use nalgebra::DVector;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::convert::{array1, array2, row_major, scalar, scalar_or_vector, vector};
use crate::dynamics::{DETACH_WORK, PyModel};
use crate::errors::{OrRaise, read_file};
use crate::transmissions::per_joint_transmissions;

type Array<'py> = Bound<'py, PyArray1<f64>>;

/// Lock a controller; a poisoned lock (a panic elsewhere, which flex-ctrl never does) is
/// recovered — a controller's state is always valid input for its next call.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Estimated work of one control step in body passes (a CRBA and a Cholesky factor, O(n²),
/// plus a few O(n) recursions).
fn step_work(n: usize) -> usize {
    n * n + 6 * n
}

/// Run `f` on the locked controller, releasing the GIL when `work` ≥ [`DETACH_WORK`].
/// No Python object is touched while the lock is held, so this cannot deadlock with the GIL.
fn run<T, R, F>(py: Python<'_>, m: &Mutex<T>, work: usize, f: F) -> PyResult<R>
where
    T: Send,
    R: Send,
    F: FnOnce(&mut T) -> Result<R, CtrlError> + Send,
{
    let job = || f(&mut lock(m));
    let result = if work >= DETACH_WORK {
        py.detach(job)
    } else {
        job()
    };
    result.or_raise(py)
}

fn copy(v: &DVector<f64>) -> Vec<f64> {
    v.as_slice().to_vec()
}

/// The measured state (q, θ, q̇, θ̇) converted from Python (θ, θ̇ of size `motors`·n).
struct StateIn {
    q: Vec<f64>,
    theta: Vec<f64>,
    dq: Vec<f64>,
    dtheta: Vec<f64>,
}

impl StateIn {
    fn new(
        [q, theta, dq, dtheta]: [&Bound<'_, PyAny>; 4],
        n: usize,
        motors: usize,
    ) -> PyResult<Self> {
        Ok(Self {
            q: vector(q, "q", n)?,
            theta: vector(theta, "theta", motors * n)?,
            dq: vector(dq, "dq", n)?,
            dtheta: vector(dtheta, "dtheta", motors * n)?,
        })
    }

    fn elastic(&self) -> ElasticState<'_> {
        ElasticState {
            q: &self.q,
            theta: &self.theta,
            dq: &self.dq,
            dtheta: &self.dtheta,
        }
    }

    fn antagonistic(&self) -> AntagonisticState<'_> {
        AntagonisticState {
            q: &self.q,
            theta: &self.theta,
            dq: &self.dq,
            dtheta: &self.dtheta,
        }
    }
}

/// A reference sample q_d … q_d⁽⁴⁾ converted from Python.
struct ReferenceIn([Vec<f64>; 5]);

impl ReferenceIn {
    fn new(args: [&Bound<'_, PyAny>; 5], n: usize) -> PyResult<Self> {
        const NAMES: [&str; 5] = ["q_d", "dq_d", "ddq_d", "d3q_d", "d4q_d"];
        let mut out: [Vec<f64>; 5] = Default::default();
        for ((slot, obj), what) in out.iter_mut().zip(args).zip(NAMES) {
            *slot = vector(obj, what, n)?;
        }
        Ok(Self(out))
    }

    fn view(&self) -> Reference<'_> {
        let [q, dq, ddq, d3q, d4q] = &self.0;
        Reference {
            q,
            dq,
            ddq,
            d3q,
            d4q,
        }
    }
}

fn model_of(model: &Bound<'_, PyModel>) -> flex_dyn::Model {
    (**model.get().model()).clone()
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

fn check_drives(py: Python<'_>, drives: &ElasticDrives, n: usize) -> PyResult<()> {
    if drives.len() == n {
        Ok(())
    } else {
        Err::<(), _>(CtrlError::DimensionMismatch {
            what: "drives",
            expected: n,
            got: drives.len(),
        })
        .or_raise(py)
    }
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
                let len = crate::convert::vector_any_len(obj, what)?.len();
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
        let get = |what: &str, obj: Option<&Bound<'_, PyAny>>| -> PyResult<Vec<f64>> {
            match obj {
                Some(obj) => scalar_or_vector(obj, what, n),
                None => Ok(vec![0.0; n]),
            }
        };
        let [b, k, d_q, d_theta] = [
            get("b", Some(b))?,
            get("k", Some(k))?,
            get("d_q", d_q)?,
            get("d_theta", d_theta)?,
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
        ElasticDrives::from_toml_str(&text, model.get().model())
            .map(|inner| Self { inner })
            .or_raise(py)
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

/// Dynamic gravity cancellation tau = tau_g + tau0, tau_g of eq. (13).
#[pyclass(frozen, module = "flexjoint", name = "GravityCancellation")]
pub struct PyGravityCancellation {
    nv: usize,
    inner: Mutex<GravityCancellation>,
}

#[pymethods]
impl PyGravityCancellation {
    #[new]
    fn new(
        py: Python<'_>,
        model: &Bound<'_, PyModel>,
        drives: &Bound<'_, PyElasticDrives>,
    ) -> PyResult<Self> {
        let m = model_of(model);
        let inner = GravityCancellation::new(&m, drives.get().inner()).or_raise(py)?;
        Ok(Self {
            nv: m.nv(),
            inner: Mutex::new(inner),
        })
    }

    /// Number of joints.
    #[getter]
    fn nv(&self) -> usize {
        self.nv
    }

    /// tau = tau_g + tau0 (12) at the measured state.
    #[allow(clippy::too_many_arguments)]
    fn compute<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        theta: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
        dtheta: &Bound<'py, PyAny>,
        tau0: &Bound<'py, PyAny>,
    ) -> PyResult<Array<'py>> {
        let n = self.nv;
        let s = StateIn::new([q, theta, dq, dtheta], n, 1)?;
        let tau0 = vector(tau0, "tau0", n)?;
        let tau = run(py, &self.inner, step_work(n), |c| {
            c.compute(&s.elastic(), &tau0).map(copy)
        })?;
        Ok(array1(py, &tau))
    }

    /// The gravity-cancelling torque tau_g of (13) at the measured state.
    fn gravity_torque<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        theta: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
        dtheta: &Bound<'py, PyAny>,
    ) -> PyResult<Array<'py>> {
        let n = self.nv;
        let s = StateIn::new([q, theta, dq, dtheta], n, 1)?;
        let tau = run(py, &self.inner, step_work(n), |c| {
            c.gravity_torque(&s.elastic()).map(copy)
        })?;
        Ok(array1(py, &tau))
    }

    fn __repr__(&self) -> String {
        format!("GravityCancellation(nv={})", self.nv)
    }
}

/// PD regulator with dynamic gravity cancellation (19-21) (Theorem 1).
#[pyclass(frozen, module = "flexjoint", name = "CancellingPd")]
pub struct PyCancellingPd {
    nv: usize,
    inner: Mutex<CancellingPd>,
}

#[pymethods]
impl PyCancellingPd {
    #[new]
    fn new(
        py: Python<'_>,
        model: &Bound<'_, PyModel>,
        drives: &Bound<'_, PyElasticDrives>,
        kp: &Bound<'_, PyAny>,
        kd: &Bound<'_, PyAny>,
        q_d: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let m = model_of(model);
        let n = m.nv();
        check_drives(py, drives.get().inner(), n)?;
        let gains = pd_gains(py, kp, kd, n)?;
        let q_d = vector(q_d, "q_d", n)?;
        let inner = CancellingPd::new(&m, drives.get().inner(), &gains, &q_d).or_raise(py)?;
        Ok(Self {
            nv: n,
            inner: Mutex::new(inner),
        })
    }

    /// Number of joints.
    #[getter]
    fn nv(&self) -> usize {
        self.nv
    }

    /// Motor torque (19) at the measured state.
    fn compute<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        theta: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
        dtheta: &Bound<'py, PyAny>,
    ) -> PyResult<Array<'py>> {
        let n = self.nv;
        let s = StateIn::new([q, theta, dq, dtheta], n, 1)?;
        let tau = run(py, &self.inner, step_work(n), |c| {
            c.compute(&s.elastic()).map(copy)
        })?;
        Ok(array1(py, &tau))
    }

    /// Change the set-point q_d.
    fn set_target(&self, py: Python<'_>, q_d: &Bound<'_, PyAny>) -> PyResult<()> {
        let q_d = vector(q_d, "q_d", self.nv)?;
        run(py, &self.inner, 0, |c| c.set_target(&q_d))
    }

    /// The PD part tau0 of the last call.
    #[getter]
    fn pd_torque<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, lock(&self.inner).pd_torque().as_slice())
    }

    /// The gravity-cancelling part tau_g of the last call.
    #[getter]
    fn gravity_torque<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, lock(&self.inner).gravity_torque().as_slice())
    }

    /// The motor position at the closed-loop equilibrium (q = q_d).
    fn motor_equilibrium<'py>(&self, py: Python<'py>) -> PyResult<Array<'py>> {
        let theta = run(py, &self.inner, 0, |c| {
            c.motor_equilibrium().map(|v| copy(&v))
        })?;
        Ok(array1(py, &theta))
    }

    fn __repr__(&self) -> String {
        format!("CancellingPd(nv={})", self.nv)
    }
}

/// The motor-PD regulation baselines share one Python interface.
macro_rules! motor_pd_class {
    ($py_ty:ident, $rust_ty:ident, $name:literal, $doc:literal, { $($extra:tt)* }) => {
        #[doc = $doc]
        #[pyclass(frozen, module = "flexjoint", name = $name)]
        pub struct $py_ty {
            nv: usize,
            inner: Mutex<$rust_ty>,
        }

        #[pymethods]
        impl $py_ty {
            /// Number of joints.
            #[getter]
            fn nv(&self) -> usize {
                self.nv
            }

            /// Motor torque at the measured state.
            fn compute<'py>(
                &self,
                py: Python<'py>,
                q: &Bound<'py, PyAny>,
                theta: &Bound<'py, PyAny>,
                dq: &Bound<'py, PyAny>,
                dtheta: &Bound<'py, PyAny>,
            ) -> PyResult<Array<'py>> {
                let n = self.nv;
                let s = StateIn::new([q, theta, dq, dtheta], n, 1)?;
                let tau = run(py, &self.inner, step_work(n), |c| {
                    c.compute(&s.elastic()).map(copy)
                })?;
                Ok(array1(py, &tau))
            }

            /// Change the set-point q_d (recomputes theta_d and g(q_d)).
            fn set_target(&self, py: Python<'_>, q_d: &Bound<'_, PyAny>) -> PyResult<()> {
                let q_d = vector(q_d, "q_d", self.nv)?;
                run(py, &self.inner, step_work(self.nv), |c| c.set_target(&q_d))
            }

            /// The motor reference theta_d = q_d + K^-1 g(q_d).
            #[getter]
            fn motor_reference<'py>(&self, py: Python<'py>) -> Array<'py> {
                array1(py, lock(&self.inner).motor_reference().as_slice())
            }

            fn __repr__(&self) -> String {
                format!("{}(nv={})", $name, self.nv)
            }

            $($extra)*
        }
    };
}

motor_pd_class!(
    PyMotorPd,
    MotorPd,
    "MotorPd",
    "Motor PD without gravity compensation: tau = KP (q_d - theta) - KD dtheta.",
    {
        #[new]
        fn new(
            py: Python<'_>,
            model: &Bound<'_, PyModel>,
            drives: &Bound<'_, PyElasticDrives>,
            kp: &Bound<'_, PyAny>,
            kd: &Bound<'_, PyAny>,
            q_d: &Bound<'_, PyAny>,
        ) -> PyResult<Self> {
            let m = model_of(model);
            let n = m.nv();
            check_drives(py, drives.get().inner(), n)?;
            let gains = pd_gains(py, kp, kd, n)?;
            let q_d = vector(q_d, "q_d", n)?;
            let inner = MotorPd::new(&m, drives.get().inner(), &gains, &q_d).or_raise(py)?;
            Ok(Self {
                nv: n,
                inner: Mutex::new(inner),
            })
        }
    }
);

motor_pd_class!(
    PyPdConstantGravity,
    PdConstantGravity,
    "PdConstantGravity",
    "PD with constant gravity compensation: tau = KP (theta_d - theta) - KD dtheta + g(q_d).",
    {
        #[new]
        fn new(
            py: Python<'_>,
            model: &Bound<'_, PyModel>,
            drives: &Bound<'_, PyElasticDrives>,
            kp: &Bound<'_, PyAny>,
            kd: &Bound<'_, PyAny>,
            q_d: &Bound<'_, PyAny>,
        ) -> PyResult<Self> {
            let m = model_of(model);
            let n = m.nv();
            check_drives(py, drives.get().inner(), n)?;
            let gains = pd_gains(py, kp, kd, n)?;
            let q_d = vector(q_d, "q_d", n)?;
            let inner =
                PdConstantGravity::new(&m, drives.get().inner(), &gains, &q_d).or_raise(py)?;
            Ok(Self {
                nv: n,
                inner: Mutex::new(inner),
            })
        }
    }
);

motor_pd_class!(
    PyPdOnlineGravity,
    PdOnlineGravity,
    "PdOnlineGravity",
    "PD with on-line gravity compensation: tau = KP (theta_d - theta) - KD dtheta + g(theta - K^-1 g(q_d)).",
    {
        #[new]
        fn new(
            py: Python<'_>,
            model: &Bound<'_, PyModel>,
            drives: &Bound<'_, PyElasticDrives>,
            kp: &Bound<'_, PyAny>,
            kd: &Bound<'_, PyAny>,
            q_d: &Bound<'_, PyAny>,
        ) -> PyResult<Self> {
            let m = model_of(model);
            let n = m.nv();
            check_drives(py, drives.get().inner(), n)?;
            let gains = pd_gains(py, kp, kd, n)?;
            let q_d = vector(q_d, "q_d", n)?;
            let inner =
                PdOnlineGravity::new(&m, drives.get().inner(), &gains, &q_d).or_raise(py)?;
            Ok(Self {
                nv: n,
                inner: Mutex::new(inner),
            })
        }
    }
);

motor_pd_class!(
    PyPdQuasiStatic,
    PdQuasiStatic,
    "PdQuasiStatic",
    "PD with quasi-static gravity compensation: tau = KP (theta_d - theta) - KD dtheta + g(qbar(theta)), qbar by Newton with warm start.",
    {
        #[new]
        #[pyo3(signature = (model, drives, kp, kd, q_d, max_iterations = 50, tolerance = 1e-12))]
        #[allow(clippy::too_many_arguments)]
        fn new(
            py: Python<'_>,
            model: &Bound<'_, PyModel>,
            drives: &Bound<'_, PyElasticDrives>,
            kp: &Bound<'_, PyAny>,
            kd: &Bound<'_, PyAny>,
            q_d: &Bound<'_, PyAny>,
            max_iterations: usize,
            tolerance: f64,
        ) -> PyResult<Self> {
            let m = model_of(model);
            let n = m.nv();
            check_drives(py, drives.get().inner(), n)?;
            let gains = pd_gains(py, kp, kd, n)?;
            let q_d = vector(q_d, "q_d", n)?;
            let options = QuasiStaticOptions {
                max_iterations,
                tolerance,
            };
            let inner =
                PdQuasiStatic::with_options(&m, drives.get().inner(), &gains, &q_d, options)
                    .or_raise(py)?;
            Ok(Self {
                nv: n,
                inner: Mutex::new(inner),
            })
        }

        /// Newton iterations of the last call.
        #[getter]
        fn iterations(&self) -> usize {
            lock(&self.inner).iterations()
        }

        /// Final residual |g(qbar) + K (qbar - theta)|_inf of the last call.
        #[getter]
        fn residual(&self) -> f64 {
            lock(&self.inner).residual()
        }

        /// qbar(theta) of the last call.
        #[getter]
        fn quasi_static_position<'py>(&self, py: Python<'py>) -> Array<'py> {
            array1(py, lock(&self.inner).quasi_static_position().as_slice())
        }

        /// Forget the warm start (the next call starts from theta).
        fn reset(&self) {
            lock(&self.inner).reset();
        }
    }
);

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

/// Feedback linearization of the elastic-joint robot (relative degree 4).
#[pyclass(frozen, module = "flexjoint", name = "FeedbackLinearization")]
pub struct PyFeedbackLinearization {
    nv: usize,
    inner: Mutex<FeedbackLinearization>,
}

#[pymethods]
impl PyFeedbackLinearization {
    #[new]
    #[pyo3(signature = (model, drives, lam = None, gains = None))]
    fn new(
        py: Python<'_>,
        model: &Bound<'_, PyModel>,
        drives: &Bound<'_, PyElasticDrives>,
        lam: Option<f64>,
        gains: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let m = model_of(model);
        let n = m.nv();
        check_drives(py, drives.get().inner(), n)?;
        let gains = fl_gains(py, n, lam, gains)?;
        let inner = FeedbackLinearization::new(&m, drives.get().inner(), &gains).or_raise(py)?;
        Ok(Self {
            nv: n,
            inner: Mutex::new(inner),
        })
    }

    /// Number of joints.
    #[getter]
    fn nv(&self) -> usize {
        self.nv
    }

    /// The tracking torque for the reference sample (q_d ... d4q_d).
    #[allow(clippy::too_many_arguments)]
    fn compute<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        theta: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
        dtheta: &Bound<'py, PyAny>,
        q_d: &Bound<'py, PyAny>,
        dq_d: &Bound<'py, PyAny>,
        ddq_d: &Bound<'py, PyAny>,
        d3q_d: &Bound<'py, PyAny>,
        d4q_d: &Bound<'py, PyAny>,
    ) -> PyResult<Array<'py>> {
        let n = self.nv;
        let s = StateIn::new([q, theta, dq, dtheta], n, 1)?;
        let r = ReferenceIn::new([q_d, dq_d, ddq_d, d3q_d, d4q_d], n)?;
        let tau = run(py, &self.inner, step_work(n), |c| {
            c.compute(&s.elastic(), &r.view()).map(copy)
        })?;
        Ok(array1(py, &tau))
    }

    /// The inner linearizing torque making q'''' = v (no outer loop).
    fn compute_with_input<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        theta: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
        dtheta: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Array<'py>> {
        let n = self.nv;
        let s = StateIn::new([q, theta, dq, dtheta], n, 1)?;
        let v = vector(v, "v", n)?;
        let tau = run(py, &self.inner, step_work(n), |c| {
            c.compute_with_input(&s.elastic(), &v).map(copy)
        })?;
        Ok(array1(py, &tau))
    }

    /// q'' computed from the state by the last call.
    #[getter]
    fn link_acceleration<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, lock(&self.inner).link_acceleration().as_slice())
    }

    /// q''' computed from the state by the last call.
    #[getter]
    fn link_jerk<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, lock(&self.inner).link_jerk().as_slice())
    }

    /// The new input v of the last call.
    #[getter]
    fn new_input<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, lock(&self.inner).new_input().as_slice())
    }

    fn __repr__(&self) -> String {
        format!("FeedbackLinearization(nv={})", self.nv)
    }
}

/// Nominal motor trajectory (tau_d, theta_d, dtheta_d) along q_d(t).
#[pyclass(frozen, module = "flexjoint", name = "Feedforward")]
pub struct PyFeedforward {
    nv: usize,
    inner: Mutex<Feedforward>,
}

type Triple<'py> = (Array<'py>, Array<'py>, Array<'py>);

#[pymethods]
impl PyFeedforward {
    #[new]
    fn new(
        py: Python<'_>,
        model: &Bound<'_, PyModel>,
        drives: &Bound<'_, PyElasticDrives>,
    ) -> PyResult<Self> {
        let m = model_of(model);
        let n = m.nv();
        check_drives(py, drives.get().inner(), n)?;
        let inner = Feedforward::new(&m, drives.get().inner()).or_raise(py)?;
        Ok(Self {
            nv: n,
            inner: Mutex::new(inner),
        })
    }

    /// Number of joints.
    #[getter]
    fn nv(&self) -> usize {
        self.nv
    }

    /// (tau_d, theta_d, dtheta_d) at one reference sample.
    fn compute<'py>(
        &self,
        py: Python<'py>,
        q_d: &Bound<'py, PyAny>,
        dq_d: &Bound<'py, PyAny>,
        ddq_d: &Bound<'py, PyAny>,
        d3q_d: &Bound<'py, PyAny>,
        d4q_d: &Bound<'py, PyAny>,
    ) -> PyResult<Triple<'py>> {
        let n = self.nv;
        let r = ReferenceIn::new([q_d, dq_d, ddq_d, d3q_d, d4q_d], n)?;
        let (tau, theta, dtheta) = run(py, &self.inner, step_work(n), |c| {
            let o = c.compute(&r.view())?;
            Ok((copy(o.tau), copy(o.theta), copy(o.dtheta)))
        })?;
        Ok((array1(py, &tau), array1(py, &theta), array1(py, &dtheta)))
    }

    fn __repr__(&self) -> String {
        format!("Feedforward(nv={})", self.nv)
    }
}

/// Feedforward plus motor PD on the trajectory errors.
#[pyclass(frozen, module = "flexjoint", name = "LinearTracking")]
pub struct PyLinearTracking {
    nv: usize,
    inner: Mutex<LinearTracking>,
}

#[pymethods]
impl PyLinearTracking {
    #[new]
    fn new(
        py: Python<'_>,
        model: &Bound<'_, PyModel>,
        drives: &Bound<'_, PyElasticDrives>,
        kp: &Bound<'_, PyAny>,
        kd: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let m = model_of(model);
        let n = m.nv();
        check_drives(py, drives.get().inner(), n)?;
        let gains = pd_gains(py, kp, kd, n)?;
        let inner = LinearTracking::new(&m, drives.get().inner(), &gains).or_raise(py)?;
        Ok(Self {
            nv: n,
            inner: Mutex::new(inner),
        })
    }

    /// Number of joints.
    #[getter]
    fn nv(&self) -> usize {
        self.nv
    }

    /// tau = tau_d + KP (theta_d - theta) + KD (dtheta_d - dtheta).
    #[allow(clippy::too_many_arguments)]
    fn compute<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        theta: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
        dtheta: &Bound<'py, PyAny>,
        q_d: &Bound<'py, PyAny>,
        dq_d: &Bound<'py, PyAny>,
        ddq_d: &Bound<'py, PyAny>,
        d3q_d: &Bound<'py, PyAny>,
        d4q_d: &Bound<'py, PyAny>,
    ) -> PyResult<Array<'py>> {
        let n = self.nv;
        let s = StateIn::new([q, theta, dq, dtheta], n, 1)?;
        let r = ReferenceIn::new([q_d, dq_d, ddq_d, d3q_d, d4q_d], n)?;
        let tau = run(py, &self.inner, step_work(n), |c| {
            c.compute(&s.elastic(), &r.view()).map(copy)
        })?;
        Ok(array1(py, &tau))
    }

    fn __repr__(&self) -> String {
        format!("LinearTracking(nv={})", self.nv)
    }
}

// ----- nonlinear flexibility and antagonistic joints -----------------------------------------

/// Dynamic gravity cancellation for joints with nonlinear flexibility, eq. (26) (n joints).
#[pyclass(frozen, module = "flexjoint", name = "NonlinearCancellation")]
pub struct PyNonlinearCancellation {
    nv: usize,
    inner: Mutex<NonlinearCancellation>,
}

#[pymethods]
impl PyNonlinearCancellation {
    #[new]
    #[pyo3(signature = (model, transmission, b, d_q = None, d_theta = None))]
    fn new(
        py: Python<'_>,
        model: &Bound<'_, PyModel>,
        transmission: &Bound<'_, PyAny>,
        b: &Bound<'_, PyAny>,
        d_q: Option<&Bound<'_, PyAny>>,
        d_theta: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let m = model_of(model);
        let n = m.nv();
        let ts = per_joint_transmissions(transmission, "transmission", n)?;
        let b = scalar_or_vector(b, "b", n)?;
        let d_q = optional_param(d_q, "d_q", n)?;
        let d_theta = optional_param(d_theta, "d_theta", n)?;
        let joints = NonlinearJoints::new(ts, &b, &d_q, &d_theta).or_raise(py)?;
        let inner = NonlinearCancellation::new(&m, &joints).or_raise(py)?;
        Ok(Self {
            nv: n,
            inner: Mutex::new(inner),
        })
    }

    /// Number of joints.
    #[getter]
    fn nv(&self) -> usize {
        self.nv
    }

    /// The motor torque tau = tau_g + alpha_g tau0 of (26) at the measured state.
    #[allow(clippy::too_many_arguments)]
    fn compute<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        theta: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
        dtheta: &Bound<'py, PyAny>,
        tau0: &Bound<'py, PyAny>,
    ) -> PyResult<Array<'py>> {
        let n = self.nv;
        let s = StateIn::new([q, theta, dq, dtheta], n, 1)?;
        let tau0 = vector(tau0, "tau0", n)?;
        let tau = run(py, &self.inner, step_work(n), |c| {
            c.compute(&s.elastic(), &tau0).map(copy)
        })?;
        Ok(array1(py, &tau))
    }

    /// The target deformation phi0 of (28) of the last call.
    #[getter]
    fn phi0<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, lock(&self.inner).phi0().as_slice())
    }

    /// Its rate dphi0 of (30) of the last call.
    #[getter]
    fn dphi0<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, lock(&self.inner).dphi0().as_slice())
    }

    /// The factor alpha_g = sigma(phi0) / sigma(phi) of the last call.
    #[getter]
    fn alpha_g<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, lock(&self.inner).alpha_g().as_slice())
    }

    /// The gravity part tau_g of the last call.
    #[getter]
    fn gravity_torque<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, lock(&self.inner).gravity_torque().as_slice())
    }

    /// Forget the previous phi0 (warm start of the Newton solve).
    fn reset(&self) {
        lock(&self.inner).reset();
    }

    fn __repr__(&self) -> String {
        format!("NonlinearCancellation(nv={})", self.nv)
    }
}

fn optional_param(obj: Option<&Bound<'_, PyAny>>, what: &str, n: usize) -> PyResult<Vec<f64>> {
    match obj {
        Some(obj) => scalar_or_vector(obj, what, n),
        None => Ok(vec![0.0; n]),
    }
}

/// Dynamic gravity cancellation for variable-stiffness antagonistic joints, law (39).
#[pyclass(frozen, module = "flexjoint", name = "VsaCancellation")]
pub struct PyVsaCancellation {
    nv: usize,
    inner: Mutex<VsaCancellation>,
}

#[pymethods]
impl PyVsaCancellation {
    #[new]
    #[pyo3(signature = (model, transmission, b, d_q = None, d_theta = None))]
    fn new(
        py: Python<'_>,
        model: &Bound<'_, PyModel>,
        transmission: &Bound<'_, PyAny>,
        b: &Bound<'_, PyAny>,
        d_q: Option<&Bound<'_, PyAny>>,
        d_theta: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let m = model_of(model);
        let n = m.nv();
        let ts = per_joint_transmissions(transmission, "transmission", n)?;
        let b = scalar_or_vector(b, "b", 2 * n)?;
        let d_q = optional_param(d_q, "d_q", n)?;
        let d_theta = optional_param(d_theta, "d_theta", 2 * n)?;
        let joints = VsaJoints::new(ts, &b, &d_q, &d_theta).or_raise(py)?;
        let inner = VsaCancellation::new(&m, &joints).or_raise(py)?;
        Ok(Self {
            nv: n,
            inner: Mutex::new(inner),
        })
    }

    /// Number of joints n (the motor vectors have 2n entries).
    #[getter]
    fn nv(&self) -> usize {
        self.nv
    }

    /// The motor torques (tau1, tau2) of (39), shape (2n,), first motors then second motors.
    #[allow(clippy::too_many_arguments)]
    fn compute<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        theta: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
        dtheta: &Bound<'py, PyAny>,
        tau0: &Bound<'py, PyAny>,
    ) -> PyResult<Array<'py>> {
        let n = self.nv;
        let s = StateIn::new([q, theta, dq, dtheta], n, 2)?;
        let tau0 = vector(tau0, "tau0", 2 * n)?;
        let tau = run(py, &self.inner, step_work(n), |c| {
            c.compute(&s.antagonistic(), &tau0).map(copy)
        })?;
        Ok(array1(py, &tau))
    }

    /// The target deformations (phi10, phi20) of (40) of the last call, shape (2n,).
    #[getter]
    fn phi0<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, lock(&self.inner).phi0().as_slice())
    }

    /// Their rates of the last call, shape (2n,).
    #[getter]
    fn dphi0<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, lock(&self.inner).dphi0().as_slice())
    }

    /// The device stiffness sigma_t = sigma(phi1) + sigma(phi2) per joint, shape (n,).
    #[getter]
    fn device_stiffness<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, lock(&self.inner).device_stiffness().as_slice())
    }

    /// Newton iterations per joint at the last call.
    #[getter]
    fn iterations(&self) -> Vec<usize> {
        lock(&self.inner).iterations().to_vec()
    }

    /// Residual of (40) per joint at the last call.
    #[getter]
    fn residuals(&self) -> Vec<f64> {
        lock(&self.inner).residuals().to_vec()
    }

    /// Mean Newton iterations per joint solve since construction.
    #[getter]
    fn mean_iterations(&self) -> f64 {
        lock(&self.inner).mean_iterations()
    }

    /// Forget the previous solutions of (40) (the branch is chosen again).
    fn reset(&self) {
        lock(&self.inner).reset();
    }

    fn __repr__(&self) -> String {
        format!("VsaCancellation(nv={})", self.nv)
    }
}

/// Gravity cancellation for antagonistic joints of constant but different stiffness (54-56).
#[pyclass(
    frozen,
    module = "flexjoint",
    name = "AntagonisticConstantCancellation"
)]
pub struct PyAntagonisticConstantCancellation {
    nv: usize,
    motors: usize,
    inner: Mutex<AntagonisticConstantCancellation>,
}

#[pymethods]
impl PyAntagonisticConstantCancellation {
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
        let k = crate::convert::vector_any_len(k, "k")?;
        if n == 0 || k.is_empty() || k.len() % n != 0 {
            return Err(PyValueError::new_err(format!(
                "k: expected m*nv entries (m motors per joint, motor-major), got {} for nv = {n}",
                k.len()
            )));
        }
        let motors = k.len() / n;
        let b = scalar_or_vector(b, "b", motors * n)?;
        let d_q = optional_param(d_q, "d_q", n)?;
        let d_theta = optional_param(d_theta, "d_theta", motors * n)?;
        let drives =
            ConstantAntagonisticDrives::new(motors, &k, &b, &d_q, &d_theta).or_raise(py)?;
        let inner = match (alpha, weights) {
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
        Ok(Self {
            nv: n,
            motors,
            inner: Mutex::new(inner),
        })
    }

    /// Number of joints n.
    #[getter]
    fn nv(&self) -> usize {
        self.nv
    }

    /// Motors per joint m.
    #[getter]
    fn motors(&self) -> usize {
        self.motors
    }

    /// The gravity shares beta (m*n, motor-major): theta - theta0 = beta g(q).
    #[getter]
    fn shares<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, lock(&self.inner).shares().as_slice())
    }

    /// The gravity part tau_g of the last call (m*n).
    #[getter]
    fn gravity_torque<'py>(&self, py: Python<'py>) -> Array<'py> {
        array1(py, lock(&self.inner).gravity_torque().as_slice())
    }

    /// The motor torques tau = tau0 + tau_g of (54) (m*n, motor-major).
    #[allow(clippy::too_many_arguments)]
    fn compute<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        theta: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
        dtheta: &Bound<'py, PyAny>,
        tau0: &Bound<'py, PyAny>,
    ) -> PyResult<Array<'py>> {
        let (n, m) = (self.nv, self.motors);
        let s = StateIn::new([q, theta, dq, dtheta], n, m)?;
        let tau0 = vector(tau0, "tau0", m * n)?;
        let tau = run(py, &self.inner, step_work(n), |c| {
            c.compute(&s.antagonistic(), &tau0).map(copy)
        })?;
        Ok(array1(py, &tau))
    }

    fn __repr__(&self) -> String {
        format!(
            "AntagonisticConstantCancellation(nv={}, motors={})",
            self.nv, self.motors
        )
    }
}

// ----- variable joint stiffness (002 slides) ---------------------------------------------------

/// The two stiffness models of the 002 slides.
#[derive(Debug, Clone, PartialEq)]
enum Stiffness {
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

fn stiffness_model(
    py: Python<'_>,
    gamma: Option<&Bound<'_, PyAny>>,
    n: usize,
) -> PyResult<Stiffness> {
    match gamma {
        None => Ok(Stiffness::Direct(DirectStiffness)),
        Some(g) => {
            let g = scalar_or_vector(g, "gamma", n)?;
            ConstantGain::new(&g).map(Stiffness::Gain).or_raise(py)
        }
    }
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

/// Feedback linearization of a robot with variable joint stiffness (002 slides).
#[pyclass(frozen, module = "flexjoint", name = "VariableStiffnessFl")]
pub struct PyVariableStiffnessFl {
    nv: usize,
    inner: Mutex<VariableStiffnessFl<Stiffness>>,
}

type Pair<'py> = (Array<'py>, Array<'py>);

#[pymethods]
impl PyVariableStiffnessFl {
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
        let m = model_of(model);
        let n = m.nv();
        let b = scalar_or_vector(motor_inertia, "motor_inertia", n)?;
        let stiffness = stiffness_model(py, gamma, n)?;
        let gains = VsGains::from_poles(n, lam, mu).or_raise(py)?;
        let inner = VariableStiffnessFl::new(&m, &b, stiffness, &gains).or_raise(py)?;
        Ok(Self {
            nv: n,
            inner: Mutex::new(inner),
        })
    }

    /// Number of joints.
    #[getter]
    fn nv(&self) -> usize {
        self.nv
    }

    /// True for stiffness model 1 (k = tau_k; the stiffness input is u_k = tau_k'').
    #[getter]
    fn dynamic_extension(&self) -> bool {
        lock(&self.inner).stiffness_model().dynamic_extension()
    }

    /// (tau, stiffness input) of the tracking law at the extended state for the reference.
    #[allow(clippy::too_many_arguments)]
    fn compute<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        theta: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
        dtheta: &Bound<'py, PyAny>,
        k: &Bound<'py, PyAny>,
        dk: &Bound<'py, PyAny>,
        q_d: &Bound<'py, PyAny>,
        dq_d: &Bound<'py, PyAny>,
        ddq_d: &Bound<'py, PyAny>,
        d3q_d: &Bound<'py, PyAny>,
        d4q_d: &Bound<'py, PyAny>,
        k_d: &Bound<'py, PyAny>,
        dk_d: &Bound<'py, PyAny>,
        ddk_d: &Bound<'py, PyAny>,
    ) -> PyResult<Pair<'py>> {
        let n = self.nv;
        let x = VsStateIn::new([q, theta, dq, dtheta, k, dk], n)?;
        let r = VsReferenceIn::new([q_d, dq_d, ddq_d, d3q_d, d4q_d, k_d, dk_d, ddk_d], n)?;
        let (tau, input) = run(py, &self.inner, step_work(n), |c| {
            let o = c.compute(&x.view(), &r.view())?;
            Ok((copy(o.tau), copy(o.stiffness_input)))
        })?;
        Ok((array1(py, &tau), array1(py, &input)))
    }

    /// (tau, stiffness input) of the inner law making q'''' = v_q, k'' = v_k.
    #[allow(clippy::too_many_arguments)]
    fn compute_with_input<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        theta: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
        dtheta: &Bound<'py, PyAny>,
        k: &Bound<'py, PyAny>,
        dk: &Bound<'py, PyAny>,
        v_q: &Bound<'py, PyAny>,
        v_k: &Bound<'py, PyAny>,
    ) -> PyResult<Pair<'py>> {
        let n = self.nv;
        let x = VsStateIn::new([q, theta, dq, dtheta, k, dk], n)?;
        let v_q = vector(v_q, "v_q", n)?;
        let v_k = vector(v_k, "v_k", n)?;
        let (tau, input) = run(py, &self.inner, step_work(n), |c| {
            let o = c.compute_with_input(&x.view(), &v_q, &v_k)?;
            Ok((copy(o.tau), copy(o.stiffness_input)))
        })?;
        Ok((array1(py, &tau), array1(py, &input)))
    }

    /// The decoupling matrix Q (2n, 2n) at the extended state.
    #[allow(clippy::too_many_arguments)]
    fn decoupling_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        theta: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
        dtheta: &Bound<'py, PyAny>,
        k: &Bound<'py, PyAny>,
        dk: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.nv;
        let x = VsStateIn::new([q, theta, dq, dtheta, k, dk], n)?;
        let qm = run(py, &self.inner, step_work(n), |c| {
            c.decoupling_matrix(&x.view()).map(row_major)
        })?;
        array2(py, 2 * n, 2 * n, qm)
    }

    fn __repr__(&self) -> String {
        format!("VariableStiffnessFl(nv={})", self.nv)
    }
}

/// Dynamic inversion along (q_d(t), k_d(t)) for variable joint stiffness (002 slides).
#[pyclass(frozen, module = "flexjoint", name = "VsFeedforward")]
pub struct PyVsFeedforward {
    nv: usize,
    inner: Mutex<VsFeedforward<Stiffness>>,
}

#[pymethods]
impl PyVsFeedforward {
    #[new]
    #[pyo3(signature = (model, motor_inertia, gamma = None))]
    fn new(
        py: Python<'_>,
        model: &Bound<'_, PyModel>,
        motor_inertia: &Bound<'_, PyAny>,
        gamma: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let m = model_of(model);
        let n = m.nv();
        let b = scalar_or_vector(motor_inertia, "motor_inertia", n)?;
        let stiffness = stiffness_model(py, gamma, n)?;
        let inner = VsFeedforward::new(&m, &b, stiffness).or_raise(py)?;
        Ok(Self {
            nv: n,
            inner: Mutex::new(inner),
        })
    }

    /// Number of joints.
    #[getter]
    fn nv(&self) -> usize {
        self.nv
    }

    /// (tau_d, theta_d, dtheta_d, ddtheta_d, tau_k_d, stiffness_input_d) at one sample.
    #[allow(clippy::too_many_arguments)]
    fn compute<'py>(
        &self,
        py: Python<'py>,
        q_d: &Bound<'py, PyAny>,
        dq_d: &Bound<'py, PyAny>,
        ddq_d: &Bound<'py, PyAny>,
        d3q_d: &Bound<'py, PyAny>,
        d4q_d: &Bound<'py, PyAny>,
        k_d: &Bound<'py, PyAny>,
        dk_d: &Bound<'py, PyAny>,
        ddk_d: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let n = self.nv;
        let r = VsReferenceIn::new([q_d, dq_d, ddq_d, d3q_d, d4q_d, k_d, dk_d, ddk_d], n)?;
        let out = run(py, &self.inner, step_work(n), |c| {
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

    fn __repr__(&self) -> String {
        format!("VsFeedforward(nv={})", self.nv)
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
