//! Every bad input gives its error (no panic), naming the offending element.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_dyn::{
    Data, DynError, Inertia, JointKind, Model, ModelBuilder, Se3, cholesky, crba, forward_dynamics,
    gravity, rnea, rnea_derivatives, samples,
};
use nalgebra::{Matrix3, Vector3};

fn link(name: &str, mass: f64, ixx: f64) -> String {
    format!(
        r#"<link name="{name}"><inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="{mass}"/>
        <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#
    )
}

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
        <origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>"#
    )
}

fn robot(parts: &[String]) -> String {
    format!("<robot name=\"r\">{}</robot>", parts.join("\n"))
}

fn err(text: &str) -> DynError {
    Model::from_urdf_str(text).expect_err("must fail")
}

#[test]
fn good_urdf_loads() {
    let m = Model::from_urdf_str(&robot(&[
        link("base", 1.0, 0.01),
        link("l1", 1.0, 0.01),
        link("l2", 1.0, 0.01),
        joint("j1", "revolute", "base", "l1"),
        joint("j2", "continuous", "l1", "l2"),
    ]))
    .unwrap();
    assert_eq!(m.nv(), 2);
    assert_eq!(m.joint_names(), ["j1", "j2"]);
    assert!(
        m.limits()[1].lower.is_infinite(),
        "continuous joints have no position limits"
    );
    assert_eq!(m.gravity(), [0.0, 0.0, -9.81]);
}

#[test]
fn malformed_xml() {
    assert!(matches!(
        err("<robot name=\"r\"><link name=\"a\"></robot>"),
        DynError::UrdfParse { .. }
    ));
    assert!(matches!(err("not xml at all"), DynError::UrdfParse { .. }));
    // The XML parser's error is the source; a semantic URDF error has none.
    let e = err("<robot name=\"r\"><link name=\"a\"></robot>");
    let source = std::error::Error::source(&e).expect("the XML error is kept");
    assert!(!source.to_string().is_empty());
    assert!(e.to_string().contains(&source.to_string()), "{e}");
    let e = err("<robot name=\"r\"><joint name=\"j\" type=\"revolute\"/></robot>");
    assert!(
        matches!(e, DynError::UrdfParse { source: None, .. }),
        "{e:?}"
    );
}

#[test]
fn missing_file_is_io_error() {
    let e = Model::from_urdf_file("/nonexistent/robot.urdf").unwrap_err();
    assert!(
        matches!(e, DynError::Io { ref path, .. } if path.contains("nonexistent")),
        "{e}"
    );
    assert!(
        e.to_string()
            .starts_with("cannot read /nonexistent/robot.urdf: "),
        "{e}"
    );
    // The operating system's error is the source, as an io::Error.
    let io = std::error::Error::source(&e)
        .and_then(|s| s.downcast_ref::<std::io::Error>())
        .expect("source() is the io::Error");
    assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
    let locked = Model::from_urdf_file_locking("/nonexistent/robot.urdf", &["j"]).unwrap_err();
    assert_eq!(locked, e);
}

#[test]
fn a_urdf_file_with_locked_joints_loads_in_one_call() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/urdf/panda.urdf");
    let m = Model::from_urdf_file_locking(path, &["panda_finger_joint1", "panda_finger_joint2"])
        .unwrap();
    assert_eq!(m.nv(), 7);
    let text = std::fs::read_to_string(path).unwrap();
    let same = Model::from_urdf_str_locking(&text, &["panda_finger_joint1", "panda_finger_joint2"])
        .unwrap();
    assert_eq!(m.joint_names(), same.joint_names());
    let e = Model::from_urdf_file_locking(path, &["no_such_joint"]).unwrap_err();
    assert!(e.to_string().contains("no_such_joint"), "{e}");
}

#[test]
fn unsupported_joints_are_named() {
    for kind in ["floating", "planar"] {
        let e = err(&robot(&[
            link("base", 1.0, 0.01),
            link("l1", 1.0, 0.01),
            joint("free", kind, "base", "l1"),
        ]));
        assert_eq!(
            e,
            DynError::UnsupportedJoint {
                name: "free".into(),
                kind: kind.into()
            },
            "{e}"
        );
        assert!(e.to_string().contains("free"));
    }
}

#[test]
fn cycle_and_roots() {
    // a → b → a: every link is a child, so there is no root.
    let e = err(&robot(&[
        link("a", 1.0, 0.01),
        link("b", 1.0, 0.01),
        joint("j1", "revolute", "a", "b"),
        joint("j2", "revolute", "b", "a"),
    ]));
    assert!(
        matches!(e, DynError::InvalidTree { ref reason } if reason.contains("cycle")),
        "{e}"
    );
    // root r plus a disconnected cycle c ↔ d.
    let e = err(&robot(&[
        link("r", 1.0, 0.01),
        link("x", 1.0, 0.01),
        link("c", 1.0, 0.01),
        link("d", 1.0, 0.01),
        joint("j0", "revolute", "r", "x"),
        joint("j1", "revolute", "c", "d"),
        joint("j2", "revolute", "d", "c"),
    ]));
    assert!(
        matches!(e, DynError::InvalidTree { ref reason } if reason.contains("cycle") && reason.contains('c')),
        "{e}"
    );
    // Two roots.
    let e = err(&robot(&[link("a", 1.0, 0.01), link("b", 1.0, 0.01)]));
    assert!(
        matches!(e, DynError::InvalidTree { ref reason } if reason.contains("several root")),
        "{e}"
    );
    // A link with two parents.
    let e = err(&robot(&[
        link("a", 1.0, 0.01),
        link("b", 1.0, 0.01),
        link("c", 1.0, 0.01),
        joint("j1", "revolute", "a", "c"),
        joint("j2", "revolute", "b", "c"),
    ]));
    assert!(
        matches!(e, DynError::InvalidTree { ref reason } if reason.contains("child of two joints")),
        "{e}"
    );
    // Unknown link.
    let e = err(&robot(&[
        link("a", 1.0, 0.01),
        joint("j1", "revolute", "a", "ghost"),
    ]));
    assert!(
        matches!(e, DynError::InvalidTree { ref reason } if reason.contains("ghost")),
        "{e}"
    );
}

#[test]
fn bad_inertia_is_named() {
    let e = err(&robot(&[
        link("base", 1.0, 0.01),
        link("heavy", -2.0, 0.01),
        joint("j1", "revolute", "base", "heavy"),
    ]));
    assert!(
        matches!(e, DynError::InvalidInertia { ref link, ref reason } if link == "heavy" && reason.contains("negative mass")),
        "{e}"
    );
    let e = err(&robot(&[
        link("base", 1.0, 0.01),
        link("odd", 1.0, -0.5),
        joint("j1", "revolute", "base", "odd"),
    ]));
    assert!(
        matches!(e, DynError::InvalidInertia { ref link, ref reason } if link == "odd" && reason.contains("positive")),
        "{e}"
    );
}

#[test]
fn zero_axis_is_rejected() {
    let text = robot(&[
        link("base", 1.0, 0.01),
        link("l1", 1.0, 0.01),
        joint("j1", "revolute", "base", "l1"),
    ])
    .replace("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 0\"/>");
    assert!(matches!(err(&text), DynError::InvalidModel { ref what, .. } if what.contains("j1")));
}

#[test]
fn locking_an_unknown_joint_is_an_error() {
    let e = Model::from_urdf_str_locking(samples::PANDA_URDF, &["no_such_joint"]).unwrap_err();
    assert!(matches!(e, DynError::InvalidModel { .. }), "{e}");
    assert_eq!(samples::panda_arm().unwrap().nv(), 7);
}

#[test]
fn wrong_sizes_and_non_finite_inputs() {
    let model = samples::ur5().unwrap();
    let mut data = Data::new(&model);
    let z = [0.0; 6];
    let e = rnea(&model, &mut data, &[0.0; 5], &z, &z).unwrap_err();
    assert_eq!(
        e,
        DynError::DimensionMismatch {
            what: "q",
            expected: 6,
            got: 5
        }
    );
    let e = rnea(&model, &mut data, &z, &[0.0; 7], &z).unwrap_err();
    assert_eq!(
        e,
        DynError::DimensionMismatch {
            what: "v",
            expected: 6,
            got: 7
        }
    );
    let mut bad = z;
    bad[3] = f64::NAN;
    assert_eq!(
        rnea(&model, &mut data, &z, &z, &bad).unwrap_err(),
        DynError::NonFinite { what: "a" }
    );
    bad[3] = f64::INFINITY;
    assert_eq!(
        gravity(&model, &mut data, &bad).unwrap_err(),
        DynError::NonFinite { what: "q" }
    );
    assert_eq!(
        rnea_derivatives(&model, &mut data, &z, &z, &z, &z, &bad).unwrap_err(),
        DynError::NonFinite { what: "snap" }
    );
    assert_eq!(
        forward_dynamics(&model, &mut data, &z, &z, &bad).unwrap_err(),
        DynError::NonFinite { what: "tau" }
    );
    // A workspace made for another model.
    let other = samples::panda().unwrap();
    let mut wrong = Data::new(&other);
    assert!(matches!(
        rnea(&model, &mut wrong, &z, &z, &z),
        Err(DynError::DimensionMismatch { .. })
    ));
    let mut m = model.clone();
    assert_eq!(
        m.set_gravity([0.0, f64::NAN, 0.0]).unwrap_err(),
        DynError::NonFinite { what: "gravity" }
    );
}

#[test]
fn singular_mass_matrix_is_an_error_not_nan() {
    // A massless body on a revolute joint: M has a zero row.
    let mut b = ModelBuilder::new("massless");
    b.add_joint(
        0,
        "j",
        JointKind::revolute([0.0, 0.0, 1.0]).unwrap(),
        Se3::IDENTITY,
        Inertia::ZERO,
    )
    .unwrap();
    let model = b.build().unwrap();
    let mut data = Data::new(&model);
    crba(&model, &mut data, &[0.3]).unwrap();
    assert_eq!(
        cholesky(&model, &mut data).unwrap_err(),
        DynError::Singular {
            what: "mass matrix"
        }
    );
    assert_eq!(
        forward_dynamics(&model, &mut data, &[0.3], &[0.0], &[1.0]).unwrap_err(),
        DynError::Singular {
            what: "mass matrix"
        }
    );
}

#[test]
fn builder_rejects_bad_parameters() {
    let mut b = ModelBuilder::new("b");
    let body = Inertia::new(1.0, Vector3::zeros(), Matrix3::identity());
    let z = JointKind::revolute([0.0, 0.0, 1.0]).unwrap();
    assert!(matches!(
        b.add_joint(3, "j", z, Se3::IDENTITY, body),
        Err(DynError::InvalidModel { .. })
    ));
    assert!(matches!(
        JointKind::prismatic([0.0, 0.0, 0.0]),
        Err(DynError::InvalidModel { .. })
    ));
    b.add_joint(0, "j", z, Se3::IDENTITY, body).unwrap();
    assert!(
        matches!(
            b.add_joint(0, "j", z, Se3::IDENTITY, body),
            Err(DynError::InvalidModel { .. })
        ),
        "duplicate name"
    );
    let neg = Inertia::new(-1.0, Vector3::zeros(), Matrix3::identity());
    assert!(matches!(
        b.add_joint(1, "k", z, Se3::IDENTITY, neg),
        Err(DynError::InvalidInertia { .. })
    ));
}

#[test]
fn parse_errors_name_line_element_and_attribute() {
    let good = robot(&[
        link("base", 1.0, 0.01),
        link("l1", 1.0, 0.01),
        joint("j1", "revolute", "base", "l1"),
    ]);
    let reason = |text: &str| match err(text) {
        DynError::UrdfParse { reason, .. } => reason,
        e => panic!("{e:?} should be UrdfParse"),
    };
    let r = reason(&good.replace(r#"<origin xyz="0 0 0.2""#, r#"<origin xyz="1  2""#));
    assert_eq!(
        r,
        "line 6, column 9: joint `j1`: origin xyz: expected 3 numbers, got `1  2`"
    );
    let r = reason(&good.replace(r#"<origin xyz="0 0 0.2""#, "<origin xyz=\"0\t0\n nan\""));
    assert!(
        r.contains("joint `j1`: origin xyz: `nan` is not finite"),
        "{r}"
    );
    let r = reason(&good.replace(r#"<mass value="1"/>"#, r#"<mass value="heavy"/>"#));
    assert!(
        r.contains("link `base`: mass value: `heavy` is not a number"),
        "{r}"
    );
    let r = reason(&good.replace(r#"ixx="0.01""#, r#"ixx="1e999""#));
    assert!(
        r.contains("link `base`: inertia ixx: `1e999` is not finite"),
        "{r}"
    );
    let r = reason(&good.replace("type=\"revolute\"", "type=\"hinge\""));
    assert!(r.contains("joint `j1`: unknown joint type `hinge`"), "{r}");
    let r = reason(&good.replace("<child link=\"l1\"/>", ""));
    assert!(r.contains("joint `j1`: no <child>"), "{r}");
    let r = reason(
        &good
            .replace("<robot ", "<robo ")
            .replace("</robot>", "</robo>"),
    );
    assert!(r.contains("not <robot>"), "{r}");
    // Whitespace of every kind separates numbers; visual and unknown elements are ignored.
    let spaced = good
        .replace(r#"xyz="0 0 0.2""#, "xyz=\" 0\t\t0 \n 0.2 \"")
        .replace(
            "<axis",
            "<visual><geometry><mesh/></geometry></visual><gazebo/><axis",
        );
    assert_eq!(
        Model::from_urdf_str(&spaced).unwrap(),
        Model::from_urdf_str(&good).unwrap()
    );
}
