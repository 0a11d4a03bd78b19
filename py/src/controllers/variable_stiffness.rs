//! Variable joint stiffness (002 slides): `VariableStiffnessFl`, `VsFeedforward`.

use flex_ctrl::{
    ConstantGain, DirectStiffness, JointSample, StiffnessDynamics, VariableStiffnessFl, VsCommand,
    VsFeedforward, VsGains, VsReference, VsState,
};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::convert::{Matrix, Pair, Tuple, array1, array2, row_major, scalar_or_vector, vector};
use crate::dynamics::PyModel;
use crate::errors::OrRaise;
use crate::wrapped::{LawCalls, ReferenceIn, StateIn, copy, law_class, lock};

use super::*;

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
