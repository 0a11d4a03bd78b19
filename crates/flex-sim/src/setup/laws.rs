//! The laws of a setup by their snake_case kind, and the initial state.

use flex_ctrl::{
    CancellingPd, CompositeControl, DampedFeedforward, ElasticDrives, ElasticLaw,
    FeedbackLinearization, FlGains, GravityCancellation, InertiaShaping, LinearTracking, MotorPd,
    PdConstantGravity, PdGains, PdOnlineGravity, PdQuasiStatic, ReferenceSample,
};
use flex_dyn::Model;

use super::parts::{Kind, at, bad, per_joint, positive, required};
use super::spec::{ControllerSpec, Values};
use crate::error::Result;
use crate::scenarios::static_motor_positions;

pub(super) fn expect_kind(c: &ControllerSpec, allowed: &[&str], plant: &str) -> Result<()> {
    if allowed.contains(&c.kind.as_str()) {
        Ok(())
    } else {
        Err(bad(
            "controller.kind",
            format!(
                "`{}` does not fit a plant of kind {plant} (use {})",
                c.kind,
                allowed.join(", ")
            ),
        ))
    }
}

/// The set-point regulators among [`ELASTIC_LAWS`].
pub(super) const REGULATORS: &[&str] = &[
    "cancelling_pd",
    "motor_pd",
    "pd_constant_gravity",
    "pd_online_gravity",
    "pd_quasi_static",
];

/// Every law of model (1–2), by its snake_case kind.
pub(super) const ELASTIC_LAWS: &[&str] = &[
    "gravity_cancellation",
    "cancelling_pd",
    "motor_pd",
    "pd_constant_gravity",
    "pd_online_gravity",
    "pd_quasi_static",
    "feedback_linearization",
    "linear_tracking",
    "composite_control",
    "inertia_shaping",
];

pub(super) fn elastic_law(
    c: &ControllerSpec,
    model: &Model,
    drives: &ElasticDrives,
    target: Option<&[f64]>,
    has_reference: bool,
) -> Result<Box<dyn ElasticLaw + Send>> {
    let n = model.nv();
    let pd = || -> Result<PdGains> {
        let kp = per_joint(
            "controller.kp",
            required("controller.kp", c.kp.as_ref())?,
            n,
        )?;
        let kd = per_joint(
            "controller.kd",
            required("controller.kd", c.kd.as_ref())?,
            n,
        )?;
        at("controller", PdGains::new(&kp, &kd))
    };
    let q_d = || required("controller.target", target);
    let needs_reference = |law: &str| {
        if has_reference {
            Ok(())
        } else {
            Err(bad(
                "reference",
                format!("{law} tracks a reference: give [reference]"),
            ))
        }
    };
    let key = "controller";
    Ok(match c.kind.as_str() {
        "gravity_cancellation" => Box::new(at(key, GravityCancellation::new(model, drives))?),
        "cancelling_pd" => Box::new(at(key, CancellingPd::new(model, drives, &pd()?, q_d()?))?),
        "motor_pd" => Box::new(at(key, MotorPd::new(model, drives, &pd()?, q_d()?))?),
        "pd_constant_gravity" => Box::new(at(
            key,
            PdConstantGravity::new(model, drives, &pd()?, q_d()?),
        )?),
        "pd_online_gravity" => Box::new(at(
            key,
            PdOnlineGravity::new(model, drives, &pd()?, q_d()?),
        )?),
        "pd_quasi_static" => Box::new(at(key, PdQuasiStatic::new(model, drives, &pd()?, q_d()?))?),
        "feedback_linearization" => {
            needs_reference("feedback_linearization")?;
            let gains = match (c.poles, &c.gains) {
                (Some(l), None) => at(
                    "controller.poles",
                    if drives.has_spring_damping() {
                        // Relative degree 3 with spring damping (001 slides).
                        FlGains::third_order_from_pole(n, positive("controller.poles", l)?)
                    } else {
                        FlGains::from_pole(n, positive("controller.poles", l)?)
                    },
                )?,
                (None, Some([k0, k1, k2, k3])) => {
                    let g =
                        |i: usize, v: &Values| per_joint(&format!("controller.gains[{i}]"), v, n);
                    at(
                        "controller.gains",
                        FlGains::new(&g(0, k0)?, &g(1, k1)?, &g(2, k2)?, &g(3, k3)?),
                    )?
                }
                (None, None) => {
                    return Err(bad(
                        "controller.poles",
                        "missing (or give controller.gains)",
                    ));
                }
                (Some(_), Some(_)) => {
                    return Err(bad(
                        "controller.gains",
                        "give either poles or gains, not both",
                    ));
                }
            };
            Box::new(at(key, FeedbackLinearization::new(model, drives, &gains))?)
        }
        "linear_tracking" => {
            needs_reference("linear_tracking")?;
            Box::new(at(key, LinearTracking::new(model, drives, &pd()?))?)
        }
        "inertia_shaping" => {
            let outer = required("controller.outer", c.outer.as_deref())?;
            if outer.kind == "inertia_shaping" {
                return Err(bad(
                    "controller.outer.kind",
                    "an inertia shaping inside an inertia shaping: give the motor-side law",
                ));
            }
            let b_theta = per_joint(
                "controller.b_theta",
                required("controller.b_theta", c.b_theta.as_ref())?,
                n,
            )?;
            // What the whole controller has, not its inner law.
            for (given, what) in [
                (outer.drives.is_some(), "drives"),
                (outer.robot.is_some(), "robot"),
                (outer.tau0.is_some(), "tau0"),
                (outer.b_theta.is_some(), "b_theta"),
                (outer.outer.is_some(), "outer"),
            ] {
                if given {
                    return Err(bad(
                        &format!("controller.outer.{what}"),
                        format!("give {what} in [controller], not in [controller.outer]"),
                    ));
                }
            }
            let own_target = outer
                .target
                .as_ref()
                .map(|t| per_joint("controller.outer.target", t, n))
                .transpose()?;
            // The outer law is built for the robot it sees: motor inertia B_θ.
            let seen = at(
                "controller.b_theta",
                drives.clone().with_motor_inertia(&b_theta),
            )?;
            let outer_law = elastic_law(
                outer,
                model,
                &seen,
                own_target.as_deref().or(target),
                has_reference,
            )
            .map_err(|e| e.rekeyed("controller.", "controller.outer."))?;
            Box::new(at(key, InertiaShaping::new(drives, &b_theta, outer_law))?)
        }
        "composite_control" => {
            needs_reference("composite_control")?;
            let zeta = positive("controller.zeta", c.zeta.unwrap_or(0.7))?;
            Box::new(at(key, CompositeControl::new(model, drives, &pd()?, zeta))?)
        }
        other => {
            let known = other.ends_with("_cancellation") || other.ends_with("_fl");
            return Err(bad(
                "controller.kind",
                if known {
                    format!(
                        "`{other}` does not fit a plant of kind elastic (use {})",
                        ELASTIC_LAWS.join(", ")
                    )
                } else {
                    format!(
                        "unknown law `{other}` (for elastic drives: {})",
                        ELASTIC_LAWS.join(", ")
                    )
                },
            ));
        }
    })
}

#[allow(clippy::too_many_arguments)]
pub(super) fn initial_state(
    init: &super::spec::InitialSpec,
    from: &str,
    kind: Kind,
    q0: &[f64],
    r0: Option<&ReferenceSample>,
    drives: Option<&ElasticDrives>,
    plant_model: &Model,
    motors: usize,
    n: usize,
) -> Result<Vec<f64>> {
    let mn = motors * n;
    let explicit = |k: &str, v: &Option<Values>, len: usize| {
        v.as_ref()
            .map(|v| per_joint(&format!("initial.{k}"), v, len))
            .transpose()
    };
    let (theta, dq, dtheta) = (
        explicit("theta", &init.theta, mn)?,
        explicit("dq", &init.dq, n)?,
        explicit("dtheta", &init.dtheta, mn)?,
    );
    let (mut th0, mut dq0, mut dth0) = (None, vec![0.0; n], vec![0.0; mn]);
    if from == "reference" {
        let (Some(r0), Kind::Elastic, Some(drives)) = (r0, kind, drives) else {
            return Err(bad(
                "initial.from",
                "\"reference\" needs a reference and elastic drives (it uses the feedforward)",
            ));
        };
        // The nominal motor state (with spring damping, the start of the internal dynamics;
        // without, the algebraic feedforward's, bit for bit).
        let mut ff = at("initial", DampedFeedforward::new(plant_model, drives))?;
        let (th, w) = at("initial", ff.initial_motor_state(0.0, &r0.view()))?;
        th0 = Some(th.as_slice().to_vec());
        dth0 = w.as_slice().to_vec();
        dq0 = r0.derivative(1).to_vec();
    }
    let th = match (theta, th0) {
        (Some(t), _) => t,
        (None, Some(t)) => t,
        (None, None) => match (kind, drives) {
            (Kind::Elastic, Some(d)) => {
                static_motor_positions(plant_model, q0, d.stiffness().as_slice())?
            }
            // Nonlinear and antagonistic joints start with the motors at the links' positions
            // unless given (their static equilibrium depends on the pre-charge).
            _ => (0..motors).flat_map(|_| q0.iter().copied()).collect(),
        },
    };
    Ok([q0.to_vec(), th, dq.unwrap_or(dq0), dtheta.unwrap_or(dth0)].concat())
}
