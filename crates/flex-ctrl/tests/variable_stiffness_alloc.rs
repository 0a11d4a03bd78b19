//! Zero heap allocations in every variable-stiffness `compute` after construction (002
//! slides laws; DESIGN §2.2), on the success and on the error path.
#![allow(unsafe_code)]
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use flex_ctrl::Reference;
use flex_ctrl::variable_stiffness::devices::{
    MiglioreQuadratic, PalliExponential, VsaCubicPolynomial,
};
use flex_ctrl::variable_stiffness::{
    AntagonisticFl, ConstantGain, DirectStiffness, DynamicExtension, JointSample,
    LinearDeviceStiffness, PsState, StiffnessFn, VariableStiffnessFl, VsFeedforward, VsGains,
    VsReference, VsState,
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

fn beta_gamma(_: usize, x: &JointSample) -> (f64, f64) {
    (-x.dk, 2.0 + (x.q - x.theta).cos())
}

#[test]
fn every_compute_is_allocation_free() {
    for model in [samples::planar_two_link(), samples::panda_arm().unwrap()] {
        let n = model.nv();
        let b = vec![0.5; n];
        let gains = VsGains::from_poles(n, 10.0, 5.0).unwrap();
        let q: Vec<f64> = (0..n).map(|i| 0.1 * i as f64).collect();
        let th: Vec<f64> = q.iter().map(|x| x - 0.01).collect();
        let v: Vec<f64> = (0..n).map(|i| 0.3 - 0.1 * i as f64).collect();
        let k = vec![500.0; n];
        let s = vec![0.3; n];
        let x = VsState {
            q: &q,
            dq: &v,
            theta: &th,
            dtheta: &v,
            k: &k,
            dk: &v,
        };
        let xp = PsState {
            q: &q,
            dq: &v,
            p: &th,
            dp: &v,
            s: &s,
            ds: &v,
        };
        let r = VsReference {
            link: Reference {
                q: &q,
                dq: &v,
                ddq: &v,
                d3q: &v,
                d4q: &v,
            },
            k: &k,
            dk: &v,
            ddk: &v,
        };
        let mut z = vec![0.0; 6 * n];
        let mut l1 = VariableStiffnessFl::new(&model, &b, DirectStiffness, &gains).unwrap();
        let mut l2 =
            VariableStiffnessFl::new(&model, &b, ConstantGain::uniform(n, 2.0).unwrap(), &gains)
                .unwrap();
        let mut l3 = VariableStiffnessFl::new(&model, &b, StiffnessFn(beta_gamma), &gains).unwrap();
        let mut ff = VsFeedforward::new(&model, &b, StiffnessFn(beta_gamma)).unwrap();
        let mut ff1 = VsFeedforward::new(&model, &b, DirectStiffness).unwrap();
        let mut lk = VariableStiffnessFl::for_linear_device(
            &model,
            vec![VsaCubicPolynomial::default(); n],
            &b,
            &gains,
        )
        .unwrap();
        let mut pa =
            AntagonisticFl::new(&model, vec![PalliExponential::default(); n], &b, &gains).unwrap();
        let mut pm =
            AntagonisticFl::new(&model, vec![MiglioreQuadratic::default(); n], &b, &gains).unwrap();
        let mut ext = DynamicExtension::new(&k, &v).unwrap();
        let mut lds =
            LinearDeviceStiffness::new(vec![MiglioreQuadratic::default(); n], &b).unwrap();
        // warm up once (nothing should be lazily allocated, but be fair)
        l1.compute(&x, &r).unwrap();
        let allocs = count(|| {
            for _ in 0..3 {
                l1.compute(&x, &r).unwrap();
                l1.compute_with_input(&x, &v, &v).unwrap();
                l1.decoupling_matrix(&x).unwrap();
                l1.linearizing_coordinates(&x, &mut z).unwrap();
                l2.compute(&x, &r).unwrap();
                l2.compute_with_input(&x, &v, &v).unwrap();
                l3.compute(&x, &r).unwrap();
                l3.decoupling_matrix(&x).unwrap();
                ff.compute(&r).unwrap();
                ff1.compute(&r).unwrap();
                lk.compute_ps(&xp, &r).unwrap();
                lk.compute_ps_with_input(&xp, &v, &v).unwrap();
                pa.compute(&xp, &r).unwrap();
                pa.compute_with_input(&xp, &v, &v).unwrap();
                pa.decoupling_matrix(&xp).unwrap();
                pm.compute(&xp, &r).unwrap();
                ext.step(&v, 1e-3).unwrap();
                lds.set_actuator_state(&s, &v).unwrap();
            }
        });
        assert_eq!(allocs, 0, "{} allocations for {}", allocs, model.name());

        // error paths: singular and non-finite inputs
        let k0 = vec![0.0; n];
        let xs = VsState { k: &k0, ..x };
        let bad = vec![f64::NAN; n];
        let xn = VsState { q: &bad, ..x };
        let sbad = vec![-10.0; n]; // Migliore k = 20s + 5 < 0
        let xps = PsState { s: &sbad, ..xp };
        let allocs = count(|| {
            assert!(l1.compute(&xs, &r).is_err());
            assert!(l2.compute_with_input(&xn, &v, &v).is_err());
            assert!(l3.decoupling_matrix(&xs).is_err());
            assert!(pm.compute(&xps, &r).is_err());
            assert!(lk.compute_ps(&PsState { q: &bad, ..xp }, &r).is_err());
        });
        assert_eq!(allocs, 0, "error path allocates for {}", model.name());
    }
}
