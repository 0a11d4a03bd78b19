//! Shared helpers of the flex-dyn integration tests.
#![allow(
    dead_code,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_dyn::{Model, samples};

/// The robots every identity test runs on: UR5, Panda, Baxter (tree), the planar two-link
/// arm, a 24-link chain and seeded random trees with prismatic joints.
pub fn robots() -> Vec<Model> {
    let mut v = vec![
        samples::ur5().unwrap(),
        samples::panda().unwrap(),
        samples::baxter().unwrap(),
        samples::planar_two_link(),
        samples::chain(24),
        samples::single_link().unwrap(),
    ];
    for seed in 1..=4 {
        v.push(samples::random_tree(9, seed));
    }
    v
}

/// max |a − b| ≤ tol · max(1, max |b|).
pub fn assert_close(what: &str, a: &[f64], b: &[f64], tol: f64) {
    assert_eq!(a.len(), b.len(), "{what}: length");
    let scale = b.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    let err = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        err <= tol * scale,
        "{what}: error {err:e} > {tol:e} × {scale:e}\n{a:?}\n{b:?}"
    );
}
