//! Your robot in the loop through the Setup API: a URDF flexjoint does not bundle (the UR10
//! of `assets/urdf/ur10.urdf`), elastic drives, feedback linearization tracking a
//! rest-to-rest motion — once with the controller's model equal to the plant, once with a
//! controller that believes K 0.01 % too high — written to MCAP for Foxglove.
//!
//! `cargo run --release --example own_robot`

use flexjoint::sim::{McapOptions, McapSink, NullSink, Setup, Sink};

const SETUP: &str = r#"
name = "ur10-fl"
[robot]
urdf = "assets/urdf/ur10.urdf"
[drives]
b = 0.5
k = 10000.0
[controller]
kind = "feedback_linearization"
poles = 20.0
[reference]
kind = "rest_to_rest"
start = [0.0, -1.2, 1.0, -0.5, 0.3, 0.0]
goal = [0.5, -0.8, 1.4, -1.0, 0.6, 0.4]
duration = 2.0
[run]
duration = 3.0
"#;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let setup = Setup::from_toml_str(SETUP)?;
    let mut experiment = setup.build()?; // every error names its key
    let out = std::env::temp_dir().join("flexjoint-own-robot.mcap");
    let mut sink = McapSink::create(&out, McapOptions::default())?;
    let summary = experiment.run(&mut sink, &mut |_, _| Ok(()))?;
    sink.finish()?;
    println!("{summary}\n  -> {}", out.display());
    assert!(summary.value < 1e-6, "exact tracking with the right model");

    // What the controller believes: K 0.01 % high.
    let mut wrong = setup.clone();
    wrong.controller.drives = Some(flexjoint::sim::setup::DrivesSpec {
        k: Some(flexjoint::sim::setup::Values::Scalar(10001.0)),
        ..Default::default()
    });
    match wrong.build()?.run(&mut NullSink::new(), &mut |_, _| Ok(())) {
        Ok(s) => println!("controller K 0.01 % high: {s}"),
        Err(e) => println!("controller K 0.01 % high: the run fails: {e}"),
    }
    Ok(())
}
