//! Zero-allocation proof (DESIGN §2.2) for the scalar building blocks: characteristic
//! evaluation, eq. (28) inversion, system (40), the warm-started solver, the rates after
//! eq. (43) and the antagonistic devices of the 002 slides.
#![allow(unsafe_code)]
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;

use flex_ctrl::antagonistic::{
    AntagonisticNewton, antagonistic_matrix, antagonistic_rates, antagonistic_rates_at,
    solve_antagonistic,
};
use flex_ctrl::transmission::{Cubic, Linear, Transmission, VsaII, solve_deformation};
use flex_ctrl::variable_stiffness::devices::{
    AntagonisticDevice, MiglioreQuadratic, PalliExponential, VsaCubicPolynomial,
};

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

struct Counting;

// SAFETY: forwards to `System`; only counts (in a thread-local `Cell`, which does not
// allocate).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Runs `f` once to warm up, then counts the allocations of a second run.
fn allocations<R>(mut f: impl FnMut() -> R) -> usize {
    black_box(f());
    let before = ALLOCATIONS.with(Cell::get);
    black_box(f());
    ALLOCATIONS.with(Cell::get) - before
}

#[test]
fn counter_works() {
    assert!(allocations(|| vec![1.0_f64; 8]) >= 1);
}

#[test]
fn characteristics_do_not_allocate() {
    let lin = Linear::new(100.0).unwrap();
    let cub = Cubic::new(100.0, 500.0).unwrap();
    let vsa = VsaII::new(800.0, 1.5).unwrap();
    let ts: [&dyn Transmission; 3] = [&lin, &cub, &vsa];
    for t in ts {
        assert_eq!(
            allocations(|| t.eval(black_box(0.2)).unwrap()),
            0,
            "{} eval",
            t.name()
        );
        assert_eq!(allocations(|| t.torque(black_box(0.2)).unwrap()), 0);
        assert_eq!(allocations(|| t.stiffness(black_box(0.2)).unwrap()), 0);
        assert_eq!(
            allocations(|| solve_deformation(t, black_box(12.0), black_box(0.0)).unwrap()),
            0,
            "{} solve_deformation",
            t.name()
        );
    }
    // error paths do not allocate either
    assert_eq!(allocations(|| vsa.eval(black_box(3.0)).is_err()), 0);
    assert_eq!(allocations(|| cub.eval(black_box(f64::NAN)).is_err()), 0);
    // generic (non-dyn) path
    assert_eq!(
        allocations(|| solve_deformation(&vsa, black_box(-7.0), 0.1).unwrap()),
        0
    );
}

#[test]
fn antagonistic_does_not_allocate() {
    let cub = Cubic::new(100.0, 500.0).unwrap();
    let vsa = VsaII::new(800.0, 1.5).unwrap();
    assert_eq!(
        allocations(|| solve_antagonistic(&cub, black_box(10.0), 220.0, (0.1, -0.02)).unwrap()),
        0
    );
    assert_eq!(
        allocations(|| solve_antagonistic(&cub, black_box(10.0), 220.0, (1.0, -1.0)).unwrap()),
        0
    );
    let st = 2.0 * vsa.stiffness(0.3).unwrap();
    assert_eq!(
        allocations(|| solve_antagonistic(&vsa, black_box(5.0), st, (0.3, -0.3)).unwrap()),
        0
    );
    // error path (singular)
    assert_eq!(
        allocations(|| solve_antagonistic(&cub, black_box(10.0), 220.0, (0.1, 0.1)).is_err()),
        0
    );
    // warm-started solver: start-up and warm steps
    let mut w = AntagonisticNewton::default();
    let mut k = 0.0_f64;
    assert_eq!(
        allocations(|| {
            k += 1.0;
            w.solve(&cub, 10.0 + 1e-3 * k, 220.0 + 1e-2 * k, (0.12, -0.05))
                .unwrap()
        }),
        0
    );
    for _ in 0..10 {
        assert_eq!(
            allocations(|| {
                k += 1.0;
                w.solve(&cub, 10.0 + 1e-3 * k, 220.0 + 1e-2 * k, (0.12, -0.05))
                    .unwrap()
            }),
            0
        );
    }
    let dynt: &dyn Transmission = &vsa;
    let mut wv = AntagonisticNewton::default();
    assert_eq!(
        allocations(|| wv.solve(dynt, black_box(5.0), st, (0.3, -0.3)).unwrap()),
        0
    );
    // rates after eq. (43)
    let a = antagonistic_matrix(&cub, 0.1136, -0.0209).unwrap();
    assert_eq!(
        allocations(|| antagonistic_matrix(&cub, 0.1136, black_box(-0.0209)).unwrap()),
        0
    );
    assert_eq!(
        allocations(|| antagonistic_rates(&a, black_box(1.0), 2.0).unwrap()),
        0
    );
    assert_eq!(
        allocations(|| antagonistic_rates_at(&cub, 0.1136, -0.0209, black_box(1.0), 2.0).unwrap()),
        0
    );
}

#[test]
fn devices_do_not_allocate() {
    let p = PalliExponential::default();
    let m = MiglioreQuadratic::default();
    let v = VsaCubicPolynomial::default();
    let ds: [&dyn AntagonisticDevice; 3] = [&p, &m, &v];
    for d in ds {
        assert_eq!(
            allocations(|| d.eval(black_box(0.3), 0.1, 0.2).unwrap()),
            0,
            "{}",
            d.name()
        );
        assert_eq!(
            allocations(|| d.eval_delta(black_box(0.1), 0.2).unwrap()),
            0
        );
        assert_eq!(
            allocations(|| d.elastic_torque(black_box(0.3), 0.1, 0.2).unwrap()),
            0
        );
        assert_eq!(
            allocations(|| d.joint_stiffness(black_box(0.3), 0.1, 0.2).unwrap()),
            0
        );
        let e = d.eval(0.3, 0.1, 0.2).unwrap();
        assert_eq!(allocations(|| e.stiffness_rate(black_box(0.1), 0.2)), 0);
        assert_eq!(
            allocations(|| e.stiffness_acceleration(black_box(0.1), 0.2, 0.3, 0.4)),
            0
        );
    }
    assert_eq!(allocations(|| p.eval(black_box(0.3), 0.1, 0.2).unwrap()), 0);
}
