//! Tests of the truncated-Taylor type `Jet` and the `Real` trait (DESIGN §2.4).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::jet::{Jet, Real};

fn close(a: f64, b: f64, rtol: f64, what: &str) {
    let scale = a.abs().max(b.abs()).max(1.0);
    assert!(
        (a - b).abs() <= rtol * scale,
        "{what}: {a} vs {b} (rtol {rtol})"
    );
}

/// Checks a jet against closed-form derivatives.
fn check_closed(j: Jet, exact: [f64; 4], what: &str) {
    for (k, (got, want)) in j.to_array().iter().zip(exact).enumerate() {
        close(*got, want, 1e-13, &format!("{what} d{k}"));
    }
}

/// Checks d1, d2, d3 of `f` on a jet against central differences of d0, d1, d2.
fn check_fd(f: impl Fn(Jet) -> Jet, x: f64, what: &str) {
    let h = 1e-5;
    let j = f(Jet::variable(x));
    let jp = f(Jet::variable(x + h));
    let jm = f(Jet::variable(x - h));
    let fd = [
        (jp.v - jm.v) / (2.0 * h),
        (jp.d1 - jm.d1) / (2.0 * h),
        (jp.d2 - jm.d2) / (2.0 * h),
    ];
    close(j.d1, fd[0], 1e-7, &format!("{what} d1 (fd)"));
    close(j.d2, fd[1], 1e-7, &format!("{what} d2 (fd)"));
    close(j.d3, fd[2], 1e-7, &format!("{what} d3 (fd)"));
}

#[test]
fn elementary_functions_closed_forms() {
    let x = 0.37;
    let v = Jet::variable(x);
    let (s, c) = x.sin_cos();
    check_closed(v.sin(), [s, c, -s, -c], "sin");
    check_closed(v.cos(), [c, -s, -c, s], "cos");
    let e = x.exp();
    check_closed(v.exp(), [e, e, e, e], "exp");
    let (sh, ch) = (x.sinh(), x.cosh());
    check_closed(v.sinh(), [sh, ch, sh, ch], "sinh");
    check_closed(v.cosh(), [ch, sh, ch, sh], "cosh");
    let r = x.sqrt();
    check_closed(
        v.sqrt(),
        [r, 0.5 / r, -0.25 / (r * r * r), 0.375 / r.powi(5)],
        "sqrt",
    );
    let w = 1.0 - x * x;
    check_closed(
        v.asin(),
        [
            x.asin(),
            w.powf(-0.5),
            x * w.powf(-1.5),
            (1.0 + 2.0 * x * x) * w.powf(-2.5),
        ],
        "asin",
    );
    check_closed(
        v.powi(5),
        [x.powi(5), 5.0 * x.powi(4), 20.0 * x.powi(3), 60.0 * x * x],
        "powi(5)",
    );
    check_closed(
        v.powi(-2),
        [
            x.powi(-2),
            -2.0 * x.powi(-3),
            6.0 * x.powi(-4),
            -24.0 * x.powi(-5),
        ],
        "powi(-2)",
    );
    check_closed(
        v.ln(),
        [x.ln(), 1.0 / x, -1.0 / (x * x), 2.0 / x.powi(3)],
        "ln",
    );
    let t = x.tanh();
    let s2 = 1.0 - t * t;
    check_closed(
        v.tanh(),
        [t, s2, -2.0 * t * s2, 2.0 * s2 * (3.0 * t * t - 1.0)],
        "tanh",
    );
}

#[test]
fn powi_at_zero_has_no_nan() {
    let j = Jet::variable(0.0).powi(2);
    assert_eq!(j.to_array(), [0.0, 0.0, 2.0, 0.0]);
    let j = Jet::variable(0.0).powi(3);
    assert_eq!(j.to_array(), [0.0, 0.0, 0.0, 6.0]);
    let j = Jet::variable(0.0).powi(0);
    assert_eq!(j.to_array(), [1.0, 0.0, 0.0, 0.0]);
    // A constant inside sqrt(0) keeps zero derivatives.
    let j = Jet::constant(0.0).sqrt();
    assert_eq!(j.to_array(), [0.0, 0.0, 0.0, 0.0]);
}

#[test]
fn elementary_functions_finite_differences() {
    for &x in &[-0.8, -0.3, 0.1, 0.45, 0.9] {
        check_fd(|v| v.sin(), x, "sin");
        check_fd(|v| v.cos(), x, "cos");
        check_fd(|v| v.tan(), x, "tan");
        check_fd(|v| v.asin(), x, "asin");
        check_fd(|v| v.atan(), x, "atan");
        check_fd(|v| v.exp(), x, "exp");
        check_fd(|v| v.sinh(), x, "sinh");
        check_fd(|v| v.cosh(), x, "cosh");
        check_fd(|v| v.tanh(), x, "tanh");
        check_fd(|v| v.powi(3), x, "powi(3)");
        check_fd(|v| v.powi(-3), x, "powi(-3)");
        check_fd(|v| (v * v + 1.0).sqrt(), x, "sqrt");
        check_fd(|v| (v * v + 1.0).ln(), x, "ln");
    }
}

#[test]
fn arithmetic_finite_differences() {
    for &x in &[-0.7, 0.2, 1.3] {
        check_fd(|v| v * v.sin() + v.exp() * 2.0 - 1.5, x, "mul/add");
        check_fd(|v| v.sin() / (v * v + 2.0), x, "div jet/jet");
        check_fd(|v| 3.0 / (v.cosh() + 0.5), x, "div f64/jet");
        check_fd(|v| (2.0 - v) * (v / 4.0) - (-v).exp(), x, "mixed");
        check_fd(
            |v| {
                let mut a = v;
                a += 1.0;
                a *= v;
                a -= v.sin();
                a /= v.cosh();
                a
            },
            x,
            "assign ops",
        );
        check_fd(|v| v.recip(), x, "recip");
    }
}

/// A characteristic written once over `Real` evaluates identically on f64 and as the value
/// of a jet.
#[test]
fn generic_function_on_f64_and_jet() {
    fn f<T: Real>(x: T) -> T {
        (x.sin() * 1.5).asin() - x * 0.5 + T::cst(2.0) * x.powi(2)
    }
    for &x in &[-0.4, 0.0, 0.3] {
        let plain = f(x);
        let jet = f(Jet::variable(x));
        assert!((plain - jet.v).abs() < 1e-15);
        assert!((Real::value(jet) - jet.value()).abs() < 1e-15);
    }
}
