//! URDF loading (urdf-rs), following Pinocchio's `buildModelFromUrdf` for a fixed base.
//!
//! - revolute, continuous (one coordinate) and prismatic joints with arbitrary axes;
//! - fixed joints merged into the parent body, their inertia moved into the parent joint frame;
//! - joint order: Pinocchio's (DESIGN §2.6) — depth-first pre-order from the root link. At each
//!   link Pinocchio (through urdfdom, which keeps joints in a `std::map`) visits the child
//!   joints sorted by joint name in byte order, not in file order; flex-dyn does the same so
//!   that coordinates match Pinocchio's on branching robots (checked on Baxter's fixture);
//! - mimic joints are independent joints;
//! - floating, planar and spherical joints → [`DynError::UnsupportedJoint`];
//! - a malformed file, no root / several roots, a cycle, a link that is the child of two
//!   joints, a joint naming an unknown link, a negative mass or a non positive semi-definite
//!   inertia → an error naming the element.
//!
//! Geometry (meshes) is ignored; `package://` paths are never resolved.

use std::collections::HashMap;

use urdf_rs::JointType;

use crate::error::{DynError, Result};
use crate::model::{JointKind, JointLimits, Model, ModelBuilder, validate_inertia};
use crate::spatial::{Inertia, Mat3, Se3, Vec3};

impl Model {
    /// Build a model from a URDF file (SI units, gravity (0, 0, −9.81)).
    pub fn from_urdf_file(path: impl AsRef<std::path::Path>) -> Result<Model> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| DynError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_urdf_str(&text)
    }

    /// Build a model from URDF text (SI units, gravity (0, 0, −9.81)).
    pub fn from_urdf_str(text: &str) -> Result<Model> {
        Self::from_urdf_str_locking(text, &[])
    }

    /// Build a model from URDF text, treating the joints named in `locked` as fixed joints at
    /// zero position (their child links merged into the parent body), e.g. to drop a gripper.
    /// Naming a joint that does not exist is an error.
    pub fn from_urdf_str_locking(text: &str, locked: &[&str]) -> Result<Model> {
        let mut robot = urdf_rs::read_from_string(text).map_err(|e| DynError::UrdfParse {
            reason: e.to_string(),
        })?;
        for name in locked {
            match robot.joints.iter_mut().find(|j| j.name == *name) {
                Some(j) => j.joint_type = JointType::Fixed,
                None => {
                    return Err(DynError::InvalidModel {
                        what: format!("locked joint `{name}`"),
                        reason: "no joint of that name in the URDF".into(),
                    });
                }
            }
        }
        build(&robot)
    }
}

fn pose(p: &urdf_rs::Pose) -> Se3 {
    Se3::from_xyz_rpy(p.xyz.0, p.rpy.0)
}

fn link_inertia(link: &urdf_rs::Link) -> Result<Inertia> {
    let i = &link.inertial;
    let t = &i.inertia;
    let local = Mat3::new(
        t.ixx, t.ixy, t.ixz, //
        t.ixy, t.iyy, t.iyz, //
        t.ixz, t.iyz, t.izz,
    );
    let origin = pose(&i.origin);
    let body = Inertia::new(i.mass.value, Vec3::zeros(), local);
    validate_inertia(&link.name, &body)?;
    // Inertia given at the inertial frame; express it in the link frame.
    Ok(origin.act_inertia(&body))
}

fn build(robot: &urdf_rs::Robot) -> Result<Model> {
    let tree_err = |reason: String| DynError::InvalidTree { reason };
    let mut links: HashMap<&str, &urdf_rs::Link> = HashMap::new();
    for link in &robot.links {
        if links.insert(link.name.as_str(), link).is_some() {
            return Err(tree_err(format!("link `{}` is defined twice", link.name)));
        }
    }
    // child link -> joint; parent link -> joints in file order.
    let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    let mut joint_names: HashMap<&str, ()> = HashMap::new();
    for joint in &robot.joints {
        if joint_names.insert(joint.name.as_str(), ()).is_some() {
            return Err(tree_err(format!("joint `{}` is defined twice", joint.name)));
        }
        for (role, l) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
            if !links.contains_key(l.as_str()) {
                return Err(tree_err(format!(
                    "joint `{}` names unknown {role} link `{l}`",
                    joint.name
                )));
            }
        }
        if let Some(other) = parent_joint.insert(joint.child.link.as_str(), joint) {
            return Err(tree_err(format!(
                "link `{}` is the child of two joints (`{}` and `{}`)",
                joint.child.link, other.name, joint.name
            )));
        }
        children
            .entry(joint.parent.link.as_str())
            .or_default()
            .push(joint);
    }
    // Pinocchio's child order: by joint name (urdfdom's std::map), see the module docs.
    for kids in children.values_mut() {
        kids.sort_by(|a, b| a.name.as_bytes().cmp(b.name.as_bytes()));
    }
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !parent_joint.contains_key(n))
        .collect();
    let root = match roots.as_slice() {
        [one] => *one,
        [] => {
            return Err(tree_err(
                "no root link (every link is the child of a joint: the joints form a cycle)".into(),
            ));
        }
        many => {
            return Err(tree_err(format!(
                "several root links (links that are no joint's child): {}",
                many.join(", ")
            )));
        }
    };

    let mut b = ModelBuilder::new(&robot.name);
    // The root link's own inertia belongs to the fixed base: it does not enter the dynamics.
    let root_link = links
        .get(root)
        .ok_or_else(|| tree_err(format!("root link `{root}` missing")))?;
    validate_inertia(&root_link.name, &link_inertia(root_link)?)?;
    b.add_frame(root, 0, Se3::IDENTITY)?;

    // Depth-first pre-order traversal (Pinocchio's numbering): a joint is numbered when it is
    // popped, and the joints below its child link are pushed so that the first one in file
    // order (Pinocchio's, by name) is expanded next. Stack entries: (joint, moving joint its parent link is attached
    // to, placement of the parent link frame in that joint's frame).
    type Stack<'a> = Vec<(&'a urdf_rs::Joint, usize, Se3)>;
    fn push_children<'a>(
        children: &HashMap<&str, Vec<&'a urdf_rs::Joint>>,
        stack: &mut Stack<'a>,
        link: &str,
        joint_idx: usize,
        at: Se3,
    ) {
        if let Some(kids) = children.get(link) {
            stack.extend(kids.iter().rev().map(|j| (*j, joint_idx, at)));
        }
    }
    let mut stack: Stack<'_> = Vec::new();
    push_children(&children, &mut stack, root, 0, Se3::IDENTITY);
    let mut reached: std::collections::HashSet<&str> = std::collections::HashSet::new();
    reached.insert(root);
    while let Some((joint, joint_idx, link_in_joint)) = stack.pop() {
        let child = joint.child.link.as_str();
        if !reached.insert(child) {
            return Err(tree_err(format!(
                "link `{child}` is reached twice: the joints form a cycle"
            )));
        }
        let child_link = links
            .get(child)
            .ok_or_else(|| tree_err(format!("link `{child}` missing")))?;
        let origin = link_in_joint.compose(&pose(&joint.origin));
        let inertia = link_inertia(child_link)?;
        let axis = joint.axis.xyz.0;
        let mut limits = JointLimits {
            lower: joint.limit.lower,
            upper: joint.limit.upper,
            velocity: joint.limit.velocity,
            effort: joint.limit.effort,
        };
        let kind = match joint.joint_type {
            JointType::Revolute => Some(JointKind::revolute(axis)),
            JointType::Continuous => {
                limits.lower = f64::NEG_INFINITY;
                limits.upper = f64::INFINITY;
                Some(JointKind::revolute(axis))
            }
            JointType::Prismatic => Some(JointKind::prismatic(axis)),
            JointType::Fixed => None,
            JointType::Floating | JointType::Planar | JointType::Spherical => {
                return Err(DynError::UnsupportedJoint {
                    name: joint.name.clone(),
                    kind: format!("{:?}", joint.joint_type).to_lowercase(),
                });
            }
        };
        match kind {
            Some(kind) => {
                let kind = kind.map_err(|_| DynError::InvalidModel {
                    what: format!("axis of joint `{}`", joint.name),
                    reason: format!("axis {axis:?} is zero or not finite"),
                })?;
                let idx =
                    b.add_joint_with_limits(joint_idx, &joint.name, kind, origin, inertia, limits)?;
                b.add_frame(child, idx, Se3::IDENTITY)?;
                push_children(&children, &mut stack, child, idx, Se3::IDENTITY);
            }
            None => {
                // Fixed joint: merge the child link into the body it is welded to.
                if joint_idx > 0 {
                    b.add_inertia(joint_idx, &origin.act_inertia(&inertia))?;
                }
                b.add_frame(child, joint_idx, origin)?;
                push_children(&children, &mut stack, child, joint_idx, origin);
            }
        }
    }
    let unreached: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !reached.contains(n))
        .collect();
    if !unreached.is_empty() {
        return Err(tree_err(format!(
            "links not connected to the root `{root}` (their joints form a cycle): {}",
            unreached.join(", ")
        )));
    }
    b.build()
}
