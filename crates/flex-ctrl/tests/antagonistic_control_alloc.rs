//! Zero heap allocations in every `compute` (and the error paths) of the nonlinear and
//! antagonistic cancellation laws — (26), (39), (54–56) of 000_daacad520e10b47d.txt — after
//! construction (DESIGN §2.2).
#![allow(unsafe_code)]
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic,
    clippy::too_many_arguments,
    clippy::needless_range_loop,
    clippy::type_complexity,
    missing_docs
)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;

use flex_ctrl::jet::Real;
use flex_ctrl::{
    AntagonisticConstantCancellation, AntagonisticState, Characteristic,
    ConstantAntagonisticDrives, Cubic, ElasticState, Linear, NonlinearCancellation,
    NonlinearJoints, SharedTransmission, VsaCancellation, VsaII, VsaJoints,
};
use flex_dyn::samples;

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
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(p, l, n) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

fn count(f: impl FnOnce()) -> usize {
    let before = COUNT.with(|c| c.get());
    f();
    COUNT.with(|c| c.get()) - before
}

struct Sinh;
impl Characteristic for Sinh {
    const NAME: &'static str = "sinh";
    fn tau_e<T: Real>(&self, phi: T) -> T {
        (phi / 0.02).sinh() * 60.0
    }
}

#[test]
fn every_compute_is_allocation_free() {
    // Nonlinear flexible joints on the Panda arm, mixed characteristics (closed form and
    // Newton).
    let panda = samples::panda_arm().unwrap();
    let n = panda.nv();
    let ts: Vec<SharedTransmission> = (0..n)
        .map(|i| -> SharedTransmission {
            match i % 4 {
                0 => Arc::new(Cubic::new(4000.0, 4e6).unwrap()),
                1 => Arc::new(Sinh),
                2 => Arc::new(VsaII::new(8000.0, 1.5).unwrap()),
                _ => Arc::new(Linear::new(3000.0).unwrap()),
            }
        })
        .collect();
    let joints = NonlinearJoints::new(ts, &vec![0.5; n], &vec![0.1; n], &vec![0.2; n]).unwrap();
    let mut nl = NonlinearCancellation::new(&panda, &joints).unwrap();
    let q: Vec<f64> = (0..n).map(|i| 0.1 * i as f64).collect();
    let th: Vec<f64> = q.iter().map(|x| x - 0.003).collect();
    let v: Vec<f64> = (0..n).map(|i| 0.3 - 0.1 * i as f64).collect();
    let s1 = ElasticState {
        q: &q,
        theta: &th,
        dq: &v,
        dtheta: &v,
    };

    // VSA on the Panda arm.
    let vj = VsaJoints::uniform(n, Cubic::new(300.0, 3e4).unwrap(), 0.2, 0.1, 0.5).unwrap();
    let mut vsa = VsaCancellation::new(&panda, &vj).unwrap();
    let mut th2: Vec<f64> = q.iter().map(|x| x - 0.1).collect();
    th2.extend(q.iter().map(|x| x + 0.1));
    let mut v2 = v.clone();
    v2.extend(v.iter().map(|x| x * 0.9));
    let s2 = AntagonisticState {
        q: &q,
        theta: &th2,
        dq: &v,
        dtheta: &v2,
    };
    let tau2 = vec![0.5; 2 * n];
    let mut sym = th2.clone();
    sym[n..].copy_from_slice(&th2[..n]);
    let singular = AntagonisticState { theta: &sym, ..s2 };

    // VSA-II single link.
    let link = samples::single_link().unwrap();
    let vj2 = VsaJoints::uniform(1, VsaII::new(800.0, 1.5).unwrap(), 50.0, 0.1, 1.0).unwrap();
    let mut vsa2 = VsaCancellation::new(&link, &vj2).unwrap();
    let s3 = AntagonisticState {
        q: &[0.0],
        theta: &[-0.3, 0.3],
        dq: &[0.1],
        dtheta: &[0.0, 0.2],
    };

    // Constant stiffness, two and three motors.
    let d2 = ConstantAntagonisticDrives::two_motor_uniform(
        n,
        (4000.0, 2500.0),
        (0.4, 0.3),
        0.2,
        (0.5, 0.8),
    )
    .unwrap();
    let mut alpha = vec![0.5; n];
    alpha.extend(vec![0.5; n]);
    let mut c2 = AntagonisticConstantCancellation::new(&panda, &d2, &alpha).unwrap();
    let d3 = ConstantAntagonisticDrives::new(
        3,
        &vec![3000.0; 3 * n],
        &vec![0.3; 3 * n],
        &vec![0.2; n],
        &vec![0.5; 3 * n],
    )
    .unwrap();
    let mut c3 =
        AntagonisticConstantCancellation::with_weights(&panda, &d3, &vec![1.0; 3 * n]).unwrap();
    let mut th3 = th2.clone();
    th3.extend(q.iter().map(|x| x - 0.01));
    let mut v3 = v2.clone();
    v3.extend(v.iter());
    let s4 = AntagonisticState {
        q: &q,
        theta: &th3,
        dq: &v,
        dtheta: &v3,
    };
    let tau3 = vec![0.1; 3 * n];

    let mut nan = v.clone();
    nan[0] = f64::NAN;
    let mut all = || {
        nl.compute(&s1, &v).unwrap();
        vsa.compute(&s2, &tau2).unwrap();
        vsa2.compute(&s3, &[1.0, -1.0]).unwrap();
        c2.compute(&s2, &tau2).unwrap();
        c3.compute(&s4, &tau3).unwrap();
        // accessors used for logging
        let _ = (
            vsa.iterations(),
            vsa.residuals(),
            vsa.mean_iterations(),
            nl.alpha_g(),
        );
        // error paths allocate nothing either
        assert!(vsa.compute(&singular, &tau2).is_err());
        assert!(nl.compute(&ElasticState { q: &q[1..], ..s1 }, &v).is_err());
        assert!(vsa.compute(&s2, &tau2[1..]).is_err());
        assert!(c2.compute(&s4, &tau2).is_err());
        assert!(nl.compute(&s1, &nan).is_err());
    };
    all();
    let c = count(|| {
        for _ in 0..3 {
            all();
        }
    });
    assert_eq!(c, 0, "{c} allocations in the controllers' compute");
    // reset() does not allocate either
    let c = count(|| {
        vsa.reset();
        nl.reset();
        vsa.compute(&s2, &tau2).unwrap();
        nl.compute(&s1, &v).unwrap();
    });
    assert_eq!(c, 0);
}
