//! Reference trajectories: each derivative is the time derivative of the one before
//! (central differences), rest-to-rest motions start and end at rest in all four
//! derivatives, waypoints are passed at their times, bad input is an error, sampling
//! allocates nothing.
#![allow(unsafe_code)]
#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use flex_ctrl::{
    Constant, CtrlError, ReferenceSample, ReferenceTrajectory, RestToRest, SineTerm, Sines, Steps,
    Trajectory, Waypoints,
};

thread_local! { static COUNT: Cell<usize> = const { Cell::new(0) }; }
struct Counting;
// SAFETY: forwards to `System`, counting on the current thread only.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(p, l) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

/// max over joints and k = 1..4 of |d/dt q⁽ᵏ⁻¹⁾ − q⁽ᵏ⁾| relative to the scale of q⁽ᵏ⁾,
/// with 4th-order central differences of step h.
fn derivative_error(r: &dyn Trajectory, t: f64, h: f64) -> f64 {
    let at = |t: f64| r.sample(t).unwrap();
    let (m2, m1, p1, p2) = (at(t - 2.0 * h), at(t - h), at(t + h), at(t + 2.0 * h));
    let c = at(t);
    let mut worst = 0.0f64;
    for k in 1..5 {
        let scale = (0..r.nv()).fold(1.0f64, |m, i| m.max(c.derivative(k)[i].abs()));
        for i in 0..r.nv() {
            let d = (m2.derivative(k - 1)[i] - 8.0 * m1.derivative(k - 1)[i]
                + 8.0 * p1.derivative(k - 1)[i]
                - p2.derivative(k - 1)[i])
                / (12.0 * h);
            worst = worst.max((d - c.derivative(k)[i]).abs() / scale);
        }
    }
    worst
}

#[test]
fn rest_to_rest_is_smooth_and_starts_and_ends_at_rest() {
    let r = RestToRest::starting_at(&[0.1, -0.5, 2.0], &[1.2, -0.4, -1.0], 0.5, 2.0).unwrap();
    for t in [0.6, 0.9, 1.3, 1.5, 2.2, 2.45] {
        let e = derivative_error(&r, t, 1e-3);
        assert!(e < 1e-6, "t = {t}: {e:e}");
    }
    for (t, q) in [
        (0.0, [0.1, -0.5, 2.0]),
        (0.5, [0.1, -0.5, 2.0]),
        (2.5, [1.2, -0.4, -1.0]),
        (9.0, [1.2, -0.4, -1.0]),
    ] {
        let s = r.sample(t).unwrap();
        for (a, b) in s.derivative(0).iter().zip(q) {
            assert!((a - b).abs() < 1e-15, "t = {t}");
        }
        for k in 1..5 {
            assert!(
                s.derivative(k).iter().all(|v| v.abs() < 1e-12),
                "t = {t}, k = {k}"
            );
        }
    }
    // Half way: the symmetric profile is at the mid point with maximum velocity
    // 630/256 · Δ/T (s′(½) = 630/2⁸).
    let s = r.sample(1.5).unwrap();
    assert!((s.derivative(0)[0] - 0.65).abs() < 1e-14);
    assert!((s.derivative(1)[0] - 630.0 / 256.0 * 1.1 / 2.0).abs() < 1e-12);
    // Leaving rest the snap grows linearly from 0: q⁽⁴⁾ ≈ 15120 ε Δ / T⁵ at t₀ + ε (no jump).
    let eps = 1e-6;
    let near = r.sample(0.5 + eps).unwrap();
    for (v, delta) in near.derivative(4).iter().zip([1.1, 0.1, -3.0]) {
        let expected = 15120.0 * eps * delta / 32.0;
        assert!(
            (v - expected).abs() < 1e-3 * expected.abs(),
            "{v} vs {expected}"
        );
    }
}

#[test]
fn sines_and_waypoints_have_exact_derivatives() {
    let sines = Sines::new(
        &[0.3, -0.2],
        vec![
            SineTerm::new(&[0.5, 0.4], &[1.0, 1.5], &[0.0, 1.0]).unwrap(),
            SineTerm::new(&[0.1, 0.0], &[7.0, 2.0], &[0.3, 0.0]).unwrap(),
        ],
    )
    .unwrap();
    for t in [0.0, 0.37, 2.1, 10.0] {
        assert!(derivative_error(&sines, t, 1e-3) < 1e-8, "t = {t}");
    }
    let s = sines.sample(0.0).unwrap();
    assert!((s.derivative(0)[0] - (0.3 + 0.1 * 0.3f64.sin())).abs() < 1e-15);
    let w = Waypoints::new(
        vec![vec![0.0, 1.0], vec![1.0, 0.0], vec![-1.0, 2.0]],
        &[1.0, 2.0, 4.0],
    )
    .unwrap();
    for (t, q) in [
        (0.0, [0.0, 1.0]),
        (1.0, [0.0, 1.0]),
        (2.0, [1.0, 0.0]),
        (4.0, [-1.0, 2.0]),
        (5.0, [-1.0, 2.0]),
    ] {
        let s = w.sample(t).unwrap();
        assert_eq!(s.derivative(0), &q, "t = {t}");
        assert!((1..5).all(|k| s.derivative(k).iter().all(|v| v.abs() < 1e-12)));
    }
    for t in [1.3, 1.9, 2.5, 3.3] {
        assert!(derivative_error(&w, t, 1e-4) < 1e-6, "t = {t}");
    }
}

#[test]
fn steps_constant_and_the_enum() {
    let steps = Steps::new(vec![vec![1.0], vec![-1.0], vec![0.0]], &[0.0, 2.5, 5.0]).unwrap();
    let v = |t: f64| steps.sample(t).unwrap().derivative(0)[0];
    assert_eq!(
        [v(-1.0), v(0.0), v(2.49), v(2.5), v(4.9), v(5.0), v(99.0)],
        [1.0, 1.0, 1.0, -1.0, -1.0, 0.0, 0.0]
    );
    let c: ReferenceTrajectory = Constant::new(&[0.5, 0.25]).unwrap().into();
    let s = c.sample(3.0).unwrap();
    assert_eq!(
        s.as_slice(),
        &[0.5, 0.25, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    );
    let view = s.view();
    assert_eq!((view.q, view.d4q), (&[0.5, 0.25][..], &[0.0, 0.0][..]));
}

#[test]
fn bad_trajectories_are_errors() {
    assert!(matches!(
        RestToRest::new(&[0.0], &[1.0], 0.0),
        Err(CtrlError::InvalidParameter { .. })
    ));
    assert!(matches!(
        RestToRest::new(&[0.0, 1.0], &[1.0], 1.0),
        Err(CtrlError::DimensionMismatch { what: "goal", .. })
    ));
    assert!(matches!(
        RestToRest::new(&[f64::NAN], &[1.0], 1.0),
        Err(CtrlError::NonFinite { .. })
    ));
    assert!(matches!(
        Waypoints::new(vec![vec![0.0], vec![1.0]], &[1.0, 1.0]),
        Err(CtrlError::InvalidParameter { .. })
    ));
    assert!(Waypoints::new(vec![], &[]).is_err());
    assert!(Sines::single(&[0.0], &[1.0, 2.0], &[1.0, 1.0], &[0.0, 0.0]).is_err());
    let r = RestToRest::new(&[0.0], &[1.0], 1.0).unwrap();
    let mut wrong = ReferenceSample::new(2);
    assert!(matches!(
        r.sample_into(0.5, &mut wrong),
        Err(CtrlError::DimensionMismatch { .. })
    ));
    let mut ok = ReferenceSample::new(1);
    assert!(matches!(
        r.sample_into(f64::NAN, &mut ok),
        Err(CtrlError::NonFinite { .. })
    ));
}

#[test]
fn sampling_is_allocation_free() {
    let all: Vec<ReferenceTrajectory> = vec![
        Constant::new(&[0.5; 7]).unwrap().into(),
        RestToRest::new(&[0.0; 7], &[1.0; 7], 2.0).unwrap().into(),
        Sines::single(&[0.0; 7], &[1.0; 7], &[2.0; 7], &[0.0; 7])
            .unwrap()
            .into(),
        Waypoints::new(vec![vec![0.0; 7], vec![1.0; 7]], &[0.0, 1.0])
            .unwrap()
            .into(),
        Steps::new(vec![vec![0.0; 7], vec![1.0; 7]], &[0.0, 1.0])
            .unwrap()
            .into(),
    ];
    let mut out = ReferenceSample::new(7);
    for r in &all {
        let before = COUNT.with(Cell::get);
        for t in [0.0, 0.5, 1.5] {
            r.sample_into(t, &mut out).unwrap();
        }
        assert_eq!(COUNT.with(Cell::get) - before, 0, "{r:?}");
    }
}
