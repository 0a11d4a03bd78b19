//! τ̇, τ̈, ġ, g̈ against finite differences of `rnea` / `gravity` along the quartic trajectory
//! q(t) = q + vt + at²/2 + jt³/6 + st⁴/24 (seeded random states; trees, chains, URDFs).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod common;
use common::{assert_close, robots};
use flex_dyn::samples::SampleRng;
use flex_dyn::{Data, gravity, gravity_derivatives, rnea, rnea_derivatives};

struct Quartic {
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    j: Vec<f64>,
    s: Vec<f64>,
}

impl Quartic {
    /// (q(t), q̇(t), q̈(t)).
    fn at(&self, t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = self.q.len();
        let mut out = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            let (q, v, a, j, s) = (self.q[i], self.v[i], self.a[i], self.j[i], self.s[i]);
            out.0[i] = q + v * t + a * t * t / 2.0 + j * t.powi(3) / 6.0 + s * t.powi(4) / 24.0;
            out.1[i] = v + a * t + j * t * t / 2.0 + s * t.powi(3) / 6.0;
            out.2[i] = a + j * t + s * t * t / 2.0;
        }
        out
    }
}

/// 6th-order central first and second derivatives from samples at t = −3h … 3h.
fn stencil(f: &[Vec<f64>; 7], h: f64) -> (Vec<f64>, Vec<f64>) {
    let n = f[0].len();
    let mut d1 = vec![0.0; n];
    let mut d2 = vec![0.0; n];
    for i in 0..n {
        let [m3, m2, m1, z, p1, p2, p3] = [
            f[0][i], f[1][i], f[2][i], f[3][i], f[4][i], f[5][i], f[6][i],
        ];
        d1[i] = (-m3 + 9.0 * m2 - 45.0 * m1 + 45.0 * p1 - 9.0 * p2 + p3) / (60.0 * h);
        d2[i] = (2.0 * m3 - 27.0 * m2 + 270.0 * m1 - 490.0 * z + 270.0 * p1 - 27.0 * p2 + 2.0 * p3)
            / (180.0 * h * h);
    }
    (d1, d2)
}

#[test]
fn high_order_rnea_matches_finite_differences() {
    let mut rng = SampleRng::new(21);
    for model in robots() {
        let n = model.nv();
        let mut data = Data::new(&model);
        for _ in 0..3 {
            let tr = Quartic {
                q: rng.vec(n, -2.0, 2.0),
                v: rng.vec(n, -1.0, 1.0),
                a: rng.vec(n, -1.0, 1.0),
                j: rng.vec(n, -1.0, 1.0),
                s: rng.vec(n, -1.0, 1.0),
            };
            let h = 1e-2;
            let mut taus: [Vec<f64>; 7] = Default::default();
            let mut gs: [Vec<f64>; 7] = Default::default();
            for (k, t) in (-3..=3).enumerate() {
                let (q, v, a) = tr.at(t as f64 * h);
                taus[k] = rnea(&model, &mut data, &q, &v, &a)
                    .unwrap()
                    .as_slice()
                    .to_vec();
                gs[k] = gravity(&model, &mut data, &q).unwrap().as_slice().to_vec();
            }
            let (fd1, fd2) = stencil(&taus, h);
            let (gd1, gd2) = stencil(&gs, h);
            let r = rnea_derivatives(&model, &mut data, &tr.q, &tr.v, &tr.a, &tr.j, &tr.s).unwrap();
            let name = model.name();
            assert_close(&format!("{name} dtau vs FD"), r.dtau.as_slice(), &fd1, 1e-7);
            assert_close(
                &format!("{name} ddtau vs FD"),
                r.ddtau.as_slice(),
                &fd2,
                1e-6,
            );
            let (_, dg, ddg) = gravity_derivatives(&model, &mut data, &tr.q, &tr.v, &tr.a).unwrap();
            assert_close(&format!("{name} dg vs FD"), dg.as_slice(), &gd1, 1e-7);
            assert_close(&format!("{name} ddg vs FD"), ddg.as_slice(), &gd2, 1e-6);
        }
    }
}

#[test]
fn prismatic_chain_closed_form() {
    // Prismatic joints along fixed axes (no rotation anywhere): body k's position is
    // Σ_{j≤k} u_j q_j + const, so M_ij = (u_i·u_j) Σ_{k≥max(i,j)} m_k is constant,
    // g_j = −(u_j·g₀) Σ_{k≥j} m_k, and τ = M q̈ + g, τ̇ = M q⁽³⁾, τ̈ = M q⁽⁴⁾.
    use flex_dyn::{Inertia, JointKind, ModelBuilder, Se3};
    use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
    let axes = [
        [1.0, 0.0, 0.0],
        [0.0, 0.6, 0.8],
        [0.0, 0.0, 1.0],
        [0.6, 0.0, -0.8],
    ];
    let masses = [1.5, 0.7, 2.0, 0.4];
    let mut b = ModelBuilder::new("prismatic_chain");
    let mut parent = 0;
    for (k, (ax, m)) in axes.iter().zip(masses).enumerate() {
        let inertia = Inertia::new(m, Vector3::new(0.1, -0.2, 0.05), Matrix3::identity() * 0.01);
        let placement = Se3::new(Matrix3::identity(), Vector3::new(0.0, 0.1 * k as f64, 0.2));
        parent = b
            .add_joint(
                parent,
                &format!("p{k}"),
                JointKind::prismatic(*ax).unwrap(),
                placement,
                inertia,
            )
            .unwrap();
    }
    let model = b.build().unwrap();
    let g0 = Vector3::from(model.gravity());
    let n = 4;
    let u: Vec<Vector3<f64>> = axes.iter().map(|a| Vector3::from(*a)).collect();
    let m = DMatrix::from_fn(n, n, |i, j| {
        u[i].dot(&u[j]) * masses[i.max(j)..].iter().sum::<f64>()
    });
    let g = DVector::from_fn(n, |j, _| -u[j].dot(&g0) * masses[j..].iter().sum::<f64>());
    let mut rng = SampleRng::new(5);
    let mut data = Data::new(&model);
    for _ in 0..5 {
        let (q, v, a, j, s) = (
            rng.vec(n, -1.0, 1.0),
            rng.vec(n, -1.0, 1.0),
            rng.vec(n, -1.0, 1.0),
            rng.vec(n, -1.0, 1.0),
            rng.vec(n, -1.0, 1.0),
        );
        let r = rnea_derivatives(&model, &mut data, &q, &v, &a, &j, &s).unwrap();
        let tau = &m * DVector::from_column_slice(&a) + &g;
        assert_close("tau", r.tau.as_slice(), tau.as_slice(), 1e-13);
        assert_close(
            "dtau",
            r.dtau.as_slice(),
            (&m * DVector::from_column_slice(&j)).as_slice(),
            1e-13,
        );
        assert_close(
            "ddtau",
            r.ddtau.as_slice(),
            (&m * DVector::from_column_slice(&s)).as_slice(),
            1e-13,
        );
    }
}
