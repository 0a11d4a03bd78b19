//! The common law traits (`ElasticLaw`, `AntagonisticLaw`, `VariableStiffnessLaw`): through the
//! trait every law gives exactly the torque of its own `compute`, the command is honoured
//! (τ₀, reference), misuse is an error, and `compute_into` allocates nothing.
#![allow(unsafe_code)]
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::BTreeSet;

use flex_ctrl::{
    AntagonisticConstantCancellation, AntagonisticLaw, AntagonisticState, CancellingPd, Command,
    ConstantAntagonisticDrives, ConstantGain, CtrlError, Cubic, ElasticDrives, ElasticLaw,
    ElasticState, FeedbackLinearization, FlGains, GravityCancellation, LinearTracking, MotorPd,
    NonlinearCancellation, NonlinearJoints, PdConstantGravity, PdGains, PdOnlineGravity,
    PdQuasiStatic, Reference, VariableStiffnessFl, VariableStiffnessLaw, VsGains, VsReference,
    VsState, VsaCancellation, VsaJoints,
};
use flex_dyn::{Model, samples};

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

struct Fixture {
    model: Model,
    drives: ElasticDrives,
    q: Vec<f64>,
    th: Vec<f64>,
    v: Vec<f64>,
    w: Vec<f64>,
    refs: [Vec<f64>; 5],
    tau0: Vec<f64>,
}

impl Fixture {
    fn new() -> Self {
        let model = samples::panda_arm().unwrap();
        let n = model.nv();
        let drives = ElasticDrives::uniform(n, 0.5, 5000.0, 0.1, 0.2).unwrap();
        let q: Vec<f64> = (0..n).map(|i| 0.1 * i as f64 - 0.2).collect();
        let th: Vec<f64> = q.iter().map(|x| x + 0.001).collect();
        let v: Vec<f64> = (0..n).map(|i| 0.3 - 0.1 * i as f64).collect();
        let w: Vec<f64> = v.iter().map(|x| 1.1 * x).collect();
        let refs =
            [0.0, 1.0, 2.0, 3.0, 4.0].map(|k| (0..n).map(|i| 0.05 * k + 0.01 * i as f64).collect());
        let tau0 = (0..n).map(|i| 0.5 - 0.2 * i as f64).collect();
        Self {
            model,
            drives,
            q,
            th,
            v,
            w,
            refs,
            tau0,
        }
    }
    fn state(&self) -> ElasticState<'_> {
        ElasticState {
            q: &self.q,
            theta: &self.th,
            dq: &self.v,
            dtheta: &self.w,
        }
    }
    fn reference(&self) -> Reference<'_> {
        let [q, dq, ddq, d3q, d4q] = &self.refs;
        Reference {
            q,
            dq,
            ddq,
            d3q,
            d4q,
        }
    }
}

/// Every elastic law boxed, with the torque its own API gives at the fixture (τ₀ and the
/// reference of the fixture where the law takes them).
fn elastic_laws(f: &Fixture) -> Vec<(Box<dyn ElasticLaw + Send>, Vec<f64>)> {
    let (m, d, s, r) = (&f.model, &f.drives, f.state(), f.reference());
    let n = m.nv();
    let gains = PdGains::uniform(n, 100.0, 10.0).unwrap();
    let qd = vec![0.2; n];
    let mut out: Vec<(Box<dyn ElasticLaw + Send>, Vec<f64>)> = Vec::new();
    macro_rules! push {
        ($law:expr, |$l:ident| $call:expr) => {{
            let mut $l = $law;
            let tau = $call.unwrap().as_slice().to_vec();
            out.push((Box::new($law), tau));
        }};
    }
    push!(GravityCancellation::new(m, d).unwrap(), |l| l
        .compute(&s, &f.tau0));
    push!(CancellingPd::new(m, d, &gains, &qd).unwrap(), |l| l
        .compute(&s));
    push!(MotorPd::new(m, d, &gains, &qd).unwrap(), |l| l.compute(&s));
    push!(PdConstantGravity::new(m, d, &gains, &qd).unwrap(), |l| l
        .compute(&s));
    push!(PdOnlineGravity::new(m, d, &gains, &qd).unwrap(), |l| l
        .compute(&s));
    push!(PdQuasiStatic::new(m, d, &gains, &qd).unwrap(), |l| l
        .compute(&s));
    let fl = FlGains::from_pole(n, 20.0).unwrap();
    push!(FeedbackLinearization::new(m, d, &fl).unwrap(), |l| l
        .compute(&s, &r));
    push!(LinearTracking::new(m, d, &gains).unwrap(), |l| l
        .compute(&s, &r));
    let joints =
        NonlinearJoints::uniform(n, Cubic::new(5000.0, 1e4).unwrap(), 0.5, 0.1, 0.2).unwrap();
    push!(NonlinearCancellation::new(m, &joints).unwrap(), |l| l
        .compute(&s, &f.tau0));
    out
}

#[test]
fn every_elastic_law_through_the_trait_equals_its_own_compute() {
    let f = Fixture::new();
    let cmd = Command::at(0.3)
        .with_tau0(&f.tau0)
        .with_reference(f.reference());
    let mut kinds = BTreeSet::new();
    for (mut law, expected) in elastic_laws(&f) {
        let mut tau = vec![f64::NAN; law.nv()];
        law.compute_into(&f.state(), &cmd, &mut tau).unwrap();
        assert_eq!(tau, expected, "{}", law.kind());
        assert!(kinds.insert(law.kind()), "duplicate kind {}", law.kind());
        // And again after a reset (the warm starts are only an accelerator).
        law.reset();
        law.compute_into(&f.state(), &cmd, &mut tau).unwrap();
        for (a, b) in tau.iter().zip(&expected) {
            assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{}", law.kind());
        }
    }
    assert_eq!(kinds.len(), 9);
}

#[test]
fn absent_tau0_is_zero_and_a_tracking_law_needs_a_reference() {
    let f = Fixture::new();
    let n = f.model.nv();
    let zeros = vec![0.0; n];
    let mut tau = vec![0.0; n];
    let mut expected = GravityCancellation::new(&f.model, &f.drives).unwrap();
    let expected = expected
        .compute(&f.state(), &zeros)
        .unwrap()
        .as_slice()
        .to_vec();
    let mut law = GravityCancellation::new(&f.model, &f.drives).unwrap();
    law.compute_into(&f.state(), &Command::at(0.0), &mut tau)
        .unwrap();
    assert_eq!(tau, expected);
    // τ₀ enters additively: the difference is τ₀ itself.
    let mut with = vec![0.0; n];
    law.compute_into(&f.state(), &Command::at(0.0).with_tau0(&f.tau0), &mut with)
        .unwrap();
    for ((a, b), t0) in with.iter().zip(&tau).zip(&f.tau0) {
        assert!((a - b - t0).abs() < 1e-9);
    }

    let mut fl =
        FeedbackLinearization::new(&f.model, &f.drives, &FlGains::from_pole(n, 20.0).unwrap())
            .unwrap();
    let err =
        ElasticLaw::compute_into(&mut fl, &f.state(), &Command::at(0.0), &mut tau).unwrap_err();
    assert!(matches!(
        err,
        CtrlError::MissingCommand {
            law: "feedback_linearization",
            ..
        }
    ));
    assert!(err.to_string().contains("reference"));

    // A wrong output buffer is an error, not a panic.
    let mut short = vec![0.0; n - 1];
    let err = law
        .compute_into(&f.state(), &Command::at(0.0), &mut short)
        .unwrap_err();
    assert!(matches!(err, CtrlError::DimensionMismatch { .. }));
    // Bad input is still rejected before any torque is written.
    let mut bad = f.q.clone();
    bad[2] = f64::NAN;
    let s = ElasticState {
        q: &bad,
        ..f.state()
    };
    assert!(matches!(
        law.compute_into(&s, &Command::at(0.0), &mut tau),
        Err(CtrlError::NonFinite { what: "q" })
    ));
}

#[test]
fn compute_into_is_allocation_free_for_every_law() {
    let f = Fixture::new();
    let cmd = Command::at(0.3)
        .with_tau0(&f.tau0)
        .with_reference(f.reference());
    for (mut law, _) in elastic_laws(&f) {
        let mut tau = vec![0.0; law.nv()];
        law.compute_into(&f.state(), &cmd, &mut tau).unwrap();
        let n = count(|| {
            for _ in 0..3 {
                law.compute_into(&f.state(), &cmd, &mut tau).unwrap();
            }
        });
        assert_eq!(n, 0, "{} allocates", law.kind());
    }

    // Antagonistic laws (single link, Sect. 5 / 6 data).
    let link = samples::single_link().unwrap();
    let vsa = VsaJoints::uniform(1, Cubic::new(100.0, 500.0).unwrap(), 50.0, 0.1, 1.0).unwrap();
    let drives = ConstantAntagonisticDrives::two_motor_uniform(
        1,
        (100.0, 50.0),
        (50.0, 50.0),
        0.1,
        (1.0, 1.0),
    )
    .unwrap();
    let mut laws: Vec<Box<dyn AntagonisticLaw + Send>> = vec![
        Box::new(VsaCancellation::new(&link, &vsa).unwrap()),
        Box::new(AntagonisticConstantCancellation::new(&link, &drives, &[0.5, 0.5]).unwrap()),
    ];
    let (q, th, dq, dth) = ([0.05], [0.35, -0.25], [0.1], [0.0, 0.2]);
    let s = AntagonisticState {
        q: &q,
        theta: &th,
        dq: &dq,
        dtheta: &dth,
    };
    let tau0 = [0.3, -0.2];
    for law in &mut laws {
        assert_eq!(law.motors(), 2);
        let mut tau = [0.0; 2];
        law.compute_into(&s, &Command::at(0.0).with_tau0(&tau0), &mut tau)
            .unwrap();
        assert!(tau.iter().all(|t| t.is_finite()));
        let n = count(|| {
            law.compute_into(&s, &Command::at(0.0).with_tau0(&tau0), &mut tau)
                .unwrap();
        });
        assert_eq!(n, 0, "{} allocates", law.kind());
    }

    // The variable-stiffness law.
    let arm = samples::planar_two_link();
    let mut vs = VariableStiffnessFl::new(
        &arm,
        &[0.05, 0.05],
        ConstantGain::uniform(2, 1.0).unwrap(),
        &VsGains::from_poles(2, 10.0, 10.0).unwrap(),
    )
    .unwrap();
    let x = [
        0.1, 0.2, 0.11, 0.22, 0.0, 0.1, 0.0, 0.0, 60.0, 40.0, 0.0, 1.0,
    ];
    let xs = VsState::from_flat(&x, 2).unwrap();
    let z = [0.0; 2];
    let k = [60.0, 40.0];
    let r = VsReference {
        link: Reference {
            q: &[0.1, 0.2],
            dq: &z,
            ddq: &z,
            d3q: &z,
            d4q: &z,
        },
        k: &k,
        dk: &z,
        ddk: &z,
    };
    let expected = vs.compute(&xs, &r).unwrap();
    let (e_tau, e_k) = (
        expected.tau.as_slice().to_vec(),
        expected.stiffness_input.as_slice().to_vec(),
    );
    let (mut tau, mut uk) = ([0.0; 2], [0.0; 2]);
    let boxed: &mut dyn VariableStiffnessLaw = &mut vs;
    boxed.compute_into(&xs, &r, &mut tau, &mut uk).unwrap();
    assert_eq!((tau.to_vec(), uk.to_vec()), (e_tau, e_k));
    assert_eq!(
        count(|| boxed.compute_into(&xs, &r, &mut tau, &mut uk).unwrap()),
        0
    );
}

#[test]
fn flat_state_views_follow_the_documented_layouts() {
    let x: Vec<f64> = (0..8).map(f64::from).collect();
    let s = ElasticState::from_flat(&x, 2).unwrap();
    assert_eq!(
        (s.q, s.theta, s.dq, s.dtheta),
        (&x[0..2], &x[2..4], &x[4..6], &x[6..8])
    );
    assert!(matches!(
        ElasticState::from_flat(&x, 3),
        Err(CtrlError::DimensionMismatch {
            expected: 12,
            got: 8,
            ..
        })
    ));
    let x: Vec<f64> = (0..12).map(f64::from).collect();
    let a = AntagonisticState::from_flat(&x, 2, 2).unwrap();
    assert_eq!(
        (a.q, a.theta, a.dq, a.dtheta),
        (&x[0..2], &x[2..6], &x[6..8], &x[8..12])
    );
    let v = VsState::from_flat(&x, 2).unwrap();
    assert_eq!(
        (v.q, v.theta, v.dq, v.dtheta, v.k, v.dk),
        (
            &x[0..2],
            &x[2..4],
            &x[4..6],
            &x[6..8],
            &x[8..10],
            &x[10..12]
        )
    );
}
