//! The single elastic joint of the 001 slides ("Single flexible joint example"): the
//! closed-loop poles of the PD law with link or motor sensors.

use flex_ctrl::{Sensors, SingleJoint};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyComplex;

use crate::errors::OrRaise;

/// `"link_link"`, `"motor_link"`, `"link_motor"`, `"motor_motor"` (position sensor, then
/// velocity sensor).
fn sensors_of(name: &str) -> PyResult<Sensors> {
    match name {
        "link_link" => Ok(Sensors::LinkLink),
        "motor_link" => Ok(Sensors::MotorLink),
        "link_motor" => Ok(Sensors::LinkMotor),
        "motor_motor" => Ok(Sensors::MotorMotor),
        other => Err(PyValueError::new_err(format!(
            "sensors: expected 'link_link', 'motor_link', 'link_motor' or 'motor_motor', got {other:?}"
        ))),
    }
}

/// The four closed-loop poles of the single elastic joint under
/// tau = kp (q_d - y_p) - kd y_v, sorted by decreasing real part.
#[pyfunction]
#[pyo3(signature = (m, b, k, sensors, kp, kd, d_spring = 0.0, f_q = 0.0, f_theta = 0.0))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn single_joint_poles<'py>(
    py: Python<'py>,
    m: f64,
    b: f64,
    k: f64,
    sensors: &str,
    kp: f64,
    kd: f64,
    d_spring: f64,
    f_q: f64,
    f_theta: f64,
) -> PyResult<Vec<Bound<'py, PyComplex>>> {
    let sensors = sensors_of(sensors)?;
    let joint = SingleJoint::new(m, b, k)
        .and_then(|j| j.with_damping(d_spring, f_q, f_theta))
        .or_raise(py)?;
    let cl = joint.closed_loop(sensors, kp, kd).or_raise(py)?;
    Ok(cl
        .poles()
        .iter()
        .map(|p| PyComplex::from_doubles(py, p.re, p.im))
        .collect())
}
