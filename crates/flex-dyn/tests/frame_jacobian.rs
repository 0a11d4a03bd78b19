//! The frame Jacobian (three conventions) and the frame classical acceleration bias against
//! finite differences of forward kinematics, the relations between the conventions, errors,
//! and zero allocations.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use flex_dyn::samples::{self, SampleRng};
use flex_dyn::spatial::axis_rotation;
use flex_dyn::{
    Data, DynError, Inertia, JointKind, Model, ModelBuilder, ReferenceFrame, Se3,
    forward_kinematics, frame_classical_acceleration_bias, frame_jacobian,
};
use nalgebra::{DMatrix, Matrix3, Vector3};

type V3 = Vector3<f64>;

const REFS: [ReferenceFrame; 3] = [
    ReferenceFrame::Local,
    ReferenceFrame::World,
    ReferenceFrame::LocalWorldAligned,
];

// ---- counting allocator (pattern of tests/alloc.rs) ------------------------------------
struct Counting;
thread_local! { static COUNT: Cell<usize> = const { Cell::new(0) }; }

// SAFETY-free: only forwards to System and counts on the current thread.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        COUNT.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        COUNT.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations(f: impl FnOnce()) -> usize {
    let before = COUNT.with(|c| c.get());
    f();
    COUNT.with(|c| c.get()) - before
}

// ---- models -----------------------------------------------------------------------------

/// A seeded random chain (`tree = false`) or tree of `n` joints, about one in three
/// prismatic, with one frame per joint at a random placement and a frame on the root.
fn random_with_frames(n: usize, seed: u64, tree: bool) -> Model {
    let mut rng = SampleRng::new(seed);
    let mut b = ModelBuilder::new("random_with_frames");
    let rot = |rng: &mut SampleRng| {
        let axis = V3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        )
        .normalize();
        let angle: f64 = rng.range(-3.0, 3.0);
        Se3::new(
            axis_rotation(&axis, angle.sin(), angle.cos()),
            V3::new(
                rng.range(-0.4, 0.4),
                rng.range(-0.4, 0.4),
                rng.range(-0.4, 0.4),
            ),
        )
    };
    b.add_frame("base", 0, rot(&mut rng)).unwrap();
    for k in 1..=n {
        let parent = if tree {
            (rng.uniform() * k as f64) as usize
        } else {
            k - 1
        };
        let axis = [
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0) + 0.5,
        ];
        let kind = if rng.uniform() < 0.33 {
            JointKind::prismatic(axis).unwrap()
        } else {
            JointKind::revolute(axis).unwrap()
        };
        let placement = rot(&mut rng);
        let body = Inertia::new(1.0, V3::new(0.1, 0.0, 0.0), Matrix3::identity() * 1e-2);
        let j = b
            .add_joint(parent, &format!("j{k}"), kind, placement, body)
            .unwrap();
        let fp = rot(&mut rng);
        b.add_frame(&format!("f{k}"), j, fp).unwrap();
    }
    b.build().unwrap()
}

fn models() -> Vec<Model> {
    vec![
        samples::panda().unwrap(),
        samples::panda_arm().unwrap(),
        samples::ur5().unwrap(),
        samples::baxter().unwrap(),
        samples::planar_two_link(),
        random_with_frames(9, 7, false),
        random_with_frames(12, 11, true),
    ]
}

fn state(model: &Model, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = SampleRng::new(seed);
    let n = model.nv();
    (rng.vec(n, -1.5, 1.5), rng.vec(n, -1.0, 1.0))
}

// ---- helpers ----------------------------------------------------------------------------

/// Rotation vector of `r` (the log of SO(3)), for small and moderate angles.
fn log3(r: &Matrix3<f64>) -> V3 {
    let w = V3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let s = w.norm();
    let c = (r.trace() - 1.0) * 0.5;
    let theta = s.atan2(c);
    if s < 1e-12 {
        w * (1.0 + theta * theta / 6.0)
    } else {
        w * (theta / s)
    }
}

/// Frame placements (all frames) at `q + t d`.
fn placements(model: &Model, data: &mut Data, q: &[f64], d: &[f64], t: f64) -> Vec<Se3> {
    let qt: Vec<f64> = q.iter().zip(d).map(|(a, b)| a + t * b).collect();
    forward_kinematics(model, data, &qt).unwrap().to_vec()
}

/// Finite-difference velocity of every frame along `q + t d` at t = 0 (4th-order central):
/// (ṗ, ω in the world, ω in the frame).
fn fd_velocity(model: &Model, data: &mut Data, q: &[f64], d: &[f64]) -> Vec<(V3, V3, V3)> {
    let h = 1e-3;
    let m0 = placements(model, data, q, d, 0.0);
    let steps: Vec<Vec<Se3>> = [-2.0, -1.0, 1.0, 2.0]
        .iter()
        .map(|k| placements(model, data, q, d, k * h))
        .collect();
    (0..m0.len())
        .map(|f| {
            let r0 = m0[f].rotation;
            let stencil = |g: &dyn Fn(&Se3) -> V3| {
                (g(&steps[0][f]) - g(&steps[1][f]) * 8.0 + g(&steps[2][f]) * 8.0 - g(&steps[3][f]))
                    / (12.0 * h)
            };
            let pd = stencil(&|m: &Se3| m.translation);
            let ww = stencil(&|m: &Se3| log3(&(m.rotation * r0.transpose())));
            let wl = stencil(&|m: &Se3| log3(&(r0.transpose() * m.rotation)));
            (pd, ww, wl)
        })
        .collect()
}

fn col(j: &DMatrix<f64>, k: usize) -> (V3, V3) {
    (
        V3::new(j[(0, k)], j[(1, k)], j[(2, k)]),
        V3::new(j[(3, k)], j[(4, k)], j[(5, k)]),
    )
}

fn close(what: &str, a: &V3, b: &V3, tol: f64) {
    let scale = b.amax().max(1.0);
    let err = (a - b).amax();
    assert!(
        err <= tol * scale,
        "{what}: error {err:e} > {tol:e} × {scale:e}\n ours {a:?}\n ref  {b:?}"
    );
}

// ---- tests ------------------------------------------------------------------------------

#[test]
fn jacobian_matches_finite_differences_of_forward_kinematics() {
    for model in models() {
        let nv = model.nv();
        let nf = model.frames().len();
        assert!(nf > 0, "{}: frames", model.name());
        let mut data = Data::new(&model);
        let mut jac = DMatrix::zeros(6, nv);
        for seed in 1..=2 {
            let (q, _) = state(&model, seed);
            // fd[k][f]: frame f's velocity for q̇ = e_k.
            let fd: Vec<Vec<(V3, V3, V3)>> = (0..nv)
                .map(|k| {
                    let mut e = vec![0.0; nv];
                    e[k] = 1.0;
                    fd_velocity(&model, &mut data, &q, &e)
                })
                .collect();
            let oms = placements(&model, &mut data, &q, &q, 0.0);
            for f in 0..nf {
                let om = oms[f];
                for r in REFS {
                    frame_jacobian(&model, &mut data, &q, f, r, &mut jac).unwrap();
                    for (k, fdk) in fd.iter().enumerate() {
                        let (pd, ww, wl) = fdk[f];
                        let (lin, ang) = match r {
                            ReferenceFrame::LocalWorldAligned => (pd, ww),
                            ReferenceFrame::Local => (om.rotation.transpose() * pd, wl),
                            ReferenceFrame::World => (pd - ww.cross(&om.translation), ww),
                        };
                        let (jl, ja) = col(&jac, k);
                        let ctx = format!("{} frame {f} {r:?} column {k}", model.name());
                        close(&format!("{ctx} linear"), &jl, &lin, 1e-7);
                        close(&format!("{ctx} angular"), &ja, &ang, 1e-7);
                    }
                }
            }
        }
    }
}

#[test]
fn columns_of_non_supporting_joints_are_zero() {
    for model in models() {
        let nv = model.nv();
        let mut data = Data::new(&model);
        let mut jac = DMatrix::from_element(6, nv, 7.0);
        let (q, _) = state(&model, 3);
        for (f, frame) in model.frames().iter().enumerate() {
            let mut support = vec![false; model.njoints()];
            let mut j = frame.parent_joint;
            while j > 0 {
                support[j] = true;
                j = model.parents()[j];
            }
            for r in REFS {
                frame_jacobian(&model, &mut data, &q, f, r, &mut jac).unwrap();
                for k in 0..nv {
                    if !support[k + 1] {
                        assert!(
                            jac.column(k).iter().all(|x| *x == 0.0),
                            "{} frame {f} {r:?}: column {k} not zero",
                            model.name()
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn conventions_are_related_by_the_frame_placement() {
    for model in models() {
        let nv = model.nv();
        let mut data = Data::new(&model);
        let (mut jl, mut jw, mut ja) = (
            DMatrix::zeros(6, nv),
            DMatrix::zeros(6, nv),
            DMatrix::zeros(6, nv),
        );
        let (q, v) = state(&model, 4);
        for f in 0..model.frames().len() {
            frame_jacobian(&model, &mut data, &q, f, ReferenceFrame::Local, &mut jl).unwrap();
            frame_jacobian(&model, &mut data, &q, f, ReferenceFrame::World, &mut jw).unwrap();
            frame_jacobian(
                &model,
                &mut data,
                &q,
                f,
                ReferenceFrame::LocalWorldAligned,
                &mut ja,
            )
            .unwrap();
            let om = data.o_m_f[f];
            let (r, p) = (om.rotation, om.translation);
            for k in 0..nv {
                let ctx = format!("{} frame {f} column {k}", model.name());
                let (l_lin, l_ang) = col(&jl, k);
                let (w_lin, w_ang) = col(&jw, k);
                let (a_lin, a_ang) = col(&ja, k);
                // LWA = rotate LOCAL by the frame rotation.
                close(&format!("{ctx} LWA lin"), &(r * l_lin), &a_lin, 1e-12);
                close(&format!("{ctx} LWA ang"), &(r * l_ang), &a_ang, 1e-12);
                // WORLD linear = LWA linear − ω × p; angular parts equal.
                close(
                    &format!("{ctx} WORLD lin"),
                    &w_lin,
                    &(a_lin - a_ang.cross(&p)),
                    1e-12,
                );
                close(&format!("{ctx} WORLD ang"), &w_ang, &a_ang, 1e-12);
            }
            // The classical accelerations are related in the same way (LWA = R · LOCAL).
            let bl = frame_classical_acceleration_bias(
                &model,
                &mut data,
                &q,
                &v,
                f,
                ReferenceFrame::Local,
            )
            .unwrap();
            let ba = frame_classical_acceleration_bias(
                &model,
                &mut data,
                &q,
                &v,
                f,
                ReferenceFrame::LocalWorldAligned,
            )
            .unwrap();
            let rl = r * V3::new(bl[0], bl[1], bl[2]);
            let ra = r * V3::new(bl[3], bl[4], bl[5]);
            close("bias LWA lin", &rl, &V3::new(ba[0], ba[1], ba[2]), 1e-12);
            close("bias LWA ang", &ra, &V3::new(ba[3], ba[4], ba[5]), 1e-12);
        }
    }
}

#[test]
fn classical_acceleration_matches_second_differences() {
    let h = 1e-3;
    for model in models() {
        let nv = model.nv();
        let mut data = Data::new(&model);
        let mut jac = DMatrix::zeros(6, nv);
        for seed in 5..=6 {
            let (q, v) = state(&model, seed);
            let m0 = placements(&model, &mut data, &q, &v, 0.0);
            let steps: Vec<Vec<Se3>> = [-2.0, -1.0, 1.0, 2.0]
                .iter()
                .map(|k| placements(&model, &mut data, &q, &v, k * h))
                .collect();
            let fd = fd_velocity(&model, &mut data, &q, &v);
            for f in 0..model.frames().len() {
                let r0 = m0[f].rotation;
                let p = m0[f].translation;
                // 4th-order central second differences (f(0) term: −30).
                let second = |g: &dyn Fn(&Se3) -> V3| {
                    (-g(&steps[0][f]) + g(&steps[1][f]) * 16.0 - g(&m0[f]) * 30.0
                        + g(&steps[2][f]) * 16.0
                        - g(&steps[3][f]))
                        / (12.0 * h * h)
                };
                let p_dd = second(&|m: &Se3| m.translation);
                // ω̇ (world) = second derivative of log(R(t) R(0)ᵀ) at 0.
                let w_d = second(&|m: &Se3| log3(&(m.rotation * r0.transpose())));
                let w = fd[f].1;
                for r in REFS {
                    let b =
                        frame_classical_acceleration_bias(&model, &mut data, &q, &v, f, r).unwrap();
                    let (lin, ang) = match r {
                        ReferenceFrame::LocalWorldAligned => (p_dd, w_d),
                        ReferenceFrame::Local => (r0.transpose() * p_dd, r0.transpose() * w_d),
                        ReferenceFrame::World => {
                            (p_dd - w_d.cross(&p) - w.cross(&w.cross(&p)), w_d)
                        }
                    };
                    let ctx = format!("{} frame {f} {r:?} seed {seed}", model.name());
                    let scale = lin.amax().max(ang.amax()).max(1.0);
                    let bl = V3::new(b[0], b[1], b[2]);
                    let ba = V3::new(b[3], b[4], b[5]);
                    assert!(
                        (bl - lin).amax() <= 1e-5 * scale,
                        "{ctx} linear: {bl:?} vs {lin:?}"
                    );
                    assert!(
                        (ba - ang).amax() <= 1e-5 * scale,
                        "{ctx} angular: {ba:?} vs {ang:?}"
                    );
                }
                // LWA: the bias is d/dt (J_LWA(q + t v) v) (first differences of J v).
                let jv = |t: f64, data: &mut Data, jac: &mut DMatrix<f64>| {
                    let qt: Vec<f64> = q.iter().zip(&v).map(|(a, b)| a + t * b).collect();
                    frame_jacobian(&model, data, &qt, f, ReferenceFrame::LocalWorldAligned, jac)
                        .unwrap();
                    &*jac * nalgebra::DVector::from_column_slice(&v)
                };
                let d = (jv(-2.0 * h, &mut data, &mut jac) - jv(-h, &mut data, &mut jac) * 8.0
                    + jv(h, &mut data, &mut jac) * 8.0
                    - jv(2.0 * h, &mut data, &mut jac))
                    / (12.0 * h);
                let b = frame_classical_acceleration_bias(
                    &model,
                    &mut data,
                    &q,
                    &v,
                    f,
                    ReferenceFrame::LocalWorldAligned,
                )
                .unwrap();
                let scale = d.amax().max(1.0);
                assert!(
                    b.iter()
                        .zip(d.iter())
                        .all(|(x, y)| (x - y).abs() <= 1e-7 * scale),
                    "{} frame {f}: LWA bias {b:?} vs d/dt(J v) {d:?}",
                    model.name()
                );
            }
        }
    }
}

#[test]
fn errors() {
    let model = samples::ur5().unwrap();
    let nv = model.nv();
    let nf = model.frames().len();
    let mut data = Data::new(&model);
    let q = vec![0.1; nv];
    let v = vec![0.2; nv];
    let mut jac = DMatrix::zeros(6, nv);
    let r = ReferenceFrame::Local;
    assert_eq!(
        frame_jacobian(&model, &mut data, &q, nf, r, &mut jac),
        Err(DynError::UnknownFrame {
            index: nf,
            nframes: nf
        })
    );
    assert_eq!(
        frame_classical_acceleration_bias(&model, &mut data, &q, &v, nf + 3, r),
        Err(DynError::UnknownFrame {
            index: nf + 3,
            nframes: nf
        })
    );
    let e = frame_jacobian(&model, &mut data, &q[1..], 0, r, &mut jac).unwrap_err();
    assert!(
        matches!(e, DynError::DimensionMismatch { what: "q", .. }),
        "{e:?}"
    );
    let mut wrong = DMatrix::zeros(6, nv + 1);
    let e = frame_jacobian(&model, &mut data, &q, 0, r, &mut wrong).unwrap_err();
    assert!(matches!(e, DynError::DimensionMismatch { .. }), "{e:?}");
    let mut wrong = DMatrix::zeros(3, nv);
    let e = frame_jacobian(&model, &mut data, &q, 0, r, &mut wrong).unwrap_err();
    assert!(matches!(e, DynError::DimensionMismatch { .. }), "{e:?}");
    let e = frame_classical_acceleration_bias(&model, &mut data, &q, &v[1..], 0, r).unwrap_err();
    assert!(
        matches!(e, DynError::DimensionMismatch { what: "v", .. }),
        "{e:?}"
    );
    let mut bad = q.clone();
    bad[2] = f64::NAN;
    let e = frame_jacobian(&model, &mut data, &bad, 0, r, &mut jac).unwrap_err();
    assert!(matches!(e, DynError::NonFinite { what: "q" }), "{e:?}");
    let e = frame_classical_acceleration_bias(&model, &mut data, &bad, &v, 0, r).unwrap_err();
    assert!(matches!(e, DynError::NonFinite { what: "q" }), "{e:?}");
    let mut bad = v.clone();
    bad[0] = f64::INFINITY;
    let e = frame_classical_acceleration_bias(&model, &mut data, &q, &bad, 0, r).unwrap_err();
    assert!(matches!(e, DynError::NonFinite { what: "v" }), "{e:?}");
    // A workspace of another model.
    let other = samples::panda().unwrap();
    let mut odata = Data::new(&other);
    let e = frame_jacobian(&model, &mut odata, &q, 0, r, &mut jac).unwrap_err();
    assert!(matches!(e, DynError::DimensionMismatch { .. }), "{e:?}");
    // The message names the index and the count.
    let msg = DynError::UnknownFrame {
        index: 9,
        nframes: 4,
    }
    .to_string();
    assert!(msg.contains('9') && msg.contains('4'), "{msg}");
}

#[test]
fn frame_kinematics_do_not_allocate() {
    for model in [samples::baxter().unwrap(), random_with_frames(12, 11, true)] {
        let nv = model.nv();
        let nf = model.frames().len();
        let mut data = Data::new(&model);
        let mut jac = DMatrix::zeros(6, nv);
        let mut wrong = DMatrix::zeros(6, nv + 1);
        let (q, v) = state(&model, 8);
        let mut run = |data: &mut Data| {
            for f in 0..nf {
                for r in REFS {
                    frame_jacobian(&model, data, &q, f, r, &mut jac).unwrap();
                    frame_classical_acceleration_bias(&model, data, &q, &v, f, r).unwrap();
                }
            }
            // Error paths must not allocate either.
            assert!(frame_jacobian(&model, data, &q, nf, REFS[0], &mut jac).is_err());
            assert!(frame_jacobian(&model, data, &q, 0, REFS[0], &mut wrong).is_err());
            assert!(
                frame_classical_acceleration_bias(&model, data, &q[1..], &v, 0, REFS[1]).is_err()
            );
        };
        run(&mut data); // warm-up
        assert_eq!(allocations(|| run(&mut data)), 0, "{}", model.name());
    }
}
