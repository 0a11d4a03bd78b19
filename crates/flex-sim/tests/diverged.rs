//! A diverging run ends with an error in plain words: the simulated time at which it stopped,
//! that the state became non-finite, and the low-level cause kept — from the library, and
//! printed cleanly by `flex-sim run --setup` (exit status 1, no panic, no backtrace).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::error::Error as _;
use std::path::PathBuf;
use std::process::Command;

use flex_sim::{Experiment, NullSink, SimError};

const BIN: &str = env!("CARGO_BIN_EXE_flex-sim");

/// The shipped `elastic-fl` setup (FL on the planar two-link arm, λ = 10) sampled with a
/// zero-order hold at 20 Hz: far too slow for the elastic mode, it blows up within ~5 s.
fn elastic_fl() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/setups/elastic-fl.toml"
    ))
}

#[test]
fn a_diverging_setup_says_when_and_what() {
    let mut x = Experiment::from_file_with(elastic_fl(), |s| {
        s.run.mode = Some("sampled".into());
        s.run.control_period = Some(0.05);
    })
    .unwrap();
    let e = x.run(&mut NullSink::new(), &mut |_, _| Ok(())).unwrap_err();
    let SimError::Diverged { t, what, cause } = &e else {
        panic!("expected Diverged, got {e:?}");
    };
    assert!(*t > 1.0 && *t < 5.0, "t = {t}");
    // The run stopped at the last finite state, within one step of t.
    let stopped = x.sim().t();
    assert!(
        stopped <= *t && *t - stopped <= 1e-4 + 1e-12,
        "{stopped} vs {t}"
    );
    assert!(x.sim().state().iter().all(|v| v.is_finite()));
    assert_eq!(*what, "state derivative");
    let msg = e.to_string();
    assert!(msg.starts_with("the simulation diverged at t = "), "{msg}");
    assert!(msg.contains(&format!("t = {t:.6} s")), "{msg}");
    assert!(msg.contains("became non-finite (NaN or inf)"), "{msg}");
    // The low-level cause is kept, as the cause and the error's source.
    let cause = cause.as_deref().expect("a cause");
    assert!(cause.is_non_finite(), "{cause}");
    assert!(msg.ends_with(&format!("; cause: {cause}")), "{msg}");
    assert_eq!(e.source().unwrap().to_string(), cause.to_string());
}

#[test]
fn the_cli_prints_a_divergence_cleanly() {
    let out = Command::new(BIN)
        .args(["run", "--setup"])
        .arg(elastic_fl())
        .args(["--mode", "sampled", "--control-period", "0.05"])
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.starts_with("flex-sim: the simulation diverged at t = "),
        "{stderr}"
    );
    assert!(stderr.contains("non-finite (NaN or inf)"), "{stderr}");
    assert!(
        !stderr.contains("panicked") && !stderr.contains("backtrace"),
        "{stderr}"
    );
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(out.stdout.is_empty());
}
