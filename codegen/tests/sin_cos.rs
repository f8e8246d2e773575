//! Accuracy tests for the `sin_cos` template that the emitter pastes into generated
//! equations of motion.

include!("../templates/sin_cos.rs");

/// Maps a finite f64 to an integer so that adjacent floats differ by one
/// (-0.0 and +0.0 both map to 0).
fn ordinal(x: f64) -> i64 {
    let b = x.to_bits() as i64;
    if b < 0 { i64::MIN - b } else { b }
}

/// Distance in units in the last place between two finite floats.
fn ulps(a: f64, b: f64) -> u64 {
    ordinal(a).abs_diff(ordinal(b))
}

/// Same value including the sign of zero, or both NaN.
fn same(a: f64, b: f64) -> bool {
    (a.is_nan() && b.is_nan()) || a.to_bits() == b.to_bits()
}

/// (x, sin x, cos x), each result the f64 nearest the exact value. Computed with
/// Python mpmath 1.3.0 at 400 bits of precision:
/// `float(mpmath.sin(mpmath.mpf(x))), float(mpmath.cos(mpmath.mpf(x)))`.
/// The x beyond 40 include the doubles nearest k*pi/2 with the smallest relative
/// distance to k*pi/2 for k < 1000 (k = 29, 58, 116, 232: about 2^-66) and for
/// k <= 2^20 (e.g. k = 204551, 554999: about 2^-72), which need the second and third
/// reduction rounds.
#[allow(clippy::approx_constant)] // the arguments are the f64 nearest pi/4, pi/2, ...
const MPMATH: [(f64, f64, f64); 36] = [
    (1e-300, 1e-300, 1.0),
    (1e-08, 1e-08, 1.0),
    (0.1, 0.09983341664682815, 0.9950041652780258),
    (0.5, 0.479425538604203, 0.8775825618903728),
    (0.7853981633974483, 0.7071067811865475, 0.7071067811865476),
    (1.0, 0.8414709848078965, 0.5403023058681398),
    (1.5707963267948966, 1.0, 6.123233995736766e-17),
    (2.0, 0.9092974268256817, -0.4161468365471424),
    (2.356194490192345, 0.7071067811865476, -0.7071067811865475),
    (3.0, 0.1411200080598672, -0.9899924966004454),
    (3.141592653589793, 1.2246467991473532e-16, -1.0),
    (3.9269908169872414, -0.7071067811865475, -0.7071067811865477),
    (4.0, -0.7568024953079282, -0.6536436208636119),
    (4.71238898038469, -1.0, -1.8369701987210297e-16),
    (5.497787143782138, -0.7071067811865477, 0.7071067811865474),
    (6.283185307179586, -2.4492935982947064e-16, 1.0),
    (-2.5, -0.5984721441039565, -0.8011436155469337),
    (10.0, -0.5440211108893698, -0.8390715290764524),
    (33.0, 0.9999118601072672, -0.013276747223059479),
    (50.0, -0.26237485370392877, 0.9649660284921133),
    (-50.0, 0.26237485370392877, 0.9649660284921133),
    (100.0, -0.5063656411097588, 0.8623188722876839),
    (355.0, -3.014435335948845e-05, -0.999999999545659),
    (1000.0, 0.8268795405320025, 0.5623790762907029),
    (12345.678, -0.7040813137533816, 0.7101193587160628),
    (100000.0, 0.03574879797201651, -0.9993608074382124),
    (1000000.0, -0.34999350217129294, 0.9367521275331447),
    (45.553093477052, 1.0, -6.189806365883577e-19),
    (91.106186954104, -1.2379612731767154e-18, -1.0),
    (182.212373908208, 2.475922546353431e-18, 1.0),
    (364.424747816416, 4.951845092706862e-18, 1.0),
    (321307.9594422229, -1.0, -4.429600834596129e-17),
    (871790.3905748408, -1.0, -4.0474943290166063e-16),
    (413441.44719405076, 1.0, -2.2756539951781544e-16),
    (1330139.333955631, 1.0, 1.0370642653211367e-15),
    (1608858.2925894638, -1.0, 1.7701418300085533e-15),
];

#[test]
fn matches_mpmath_to_one_ulp() {
    let mut worst = 0;
    for &(x, sin_ref, cos_ref) in &MPMATH {
        let (s, c) = sin_cos(x);
        let es = ulps(s, sin_ref);
        let ec = ulps(c, cos_ref);
        assert!(es <= 1, "sin({x:e}) = {s:e}, mpmath {sin_ref:e}: {es} ulp");
        assert!(ec <= 1, "cos({x:e}) = {c:e}, mpmath {cos_ref:e}: {ec} ulp");
        worst = worst.max(es).max(ec);
        // odd and even symmetry hold exactly
        let (sn, cn) = sin_cos(-x);
        assert!(same(sn, -s) && same(cn, c), "symmetry at {x:e}");
    }
    println!("max error against mpmath: {worst} ulp");
}

/// Dense sweep of [-50, 50] against std's `sin` and `cos` (glibc/libm, themselves
/// within about half an ulp).
#[test]
fn dense_sweep_matches_std() {
    // about 0.5 s in debug
    let n: u32 = 1_000_000;
    let h = 100.0 / f64::from(n);
    let (mut max_abs, mut max_ulps) = (0.0f64, 0u64);
    for i in 0..n {
        // irrational offset so the points are not round decimals
        let x = -50.0 + (f64::from(i) + 0.412_345_678_9) * h;
        let (s, c) = sin_cos(x);
        for (got, want, name) in [(s, x.sin(), "sin"), (c, x.cos(), "cos")] {
            let abs = (got - want).abs();
            assert!(abs <= 3e-16, "{name}({x:e}) = {got:e}, std {want:e}");
            max_abs = max_abs.max(abs);
            // relative accuracy everywhere on the sweep, but assert it only
            // away from zeros (std's own half ulp matters there)
            if want.abs() >= 1e-3 {
                let u = ulps(got, want);
                assert!(u <= 2, "{name}({x:e}) = {got:e}, std {want:e}: {u} ulp");
                max_ulps = max_ulps.max(u);
            }
        }
    }
    println!("sweep of {n} points: max abs error {max_abs:e}, max {max_ulps} ulp vs std");
}

#[test]
fn pythagorean_identity() {
    let n = 100_000;
    let mut worst = 0.0f64;
    for i in 0..n {
        let x = -100.0 + 200.0 * (f64::from(i) + 0.5) / f64::from(n);
        let (s, c) = sin_cos(x);
        let e = (s * s + c * c - 1.0).abs();
        worst = worst.max(e);
    }
    // s*s + c*c rounds three times; a few ulps of 1 at most
    assert!(
        worst <= 2.0 * f64::EPSILON,
        "|sin^2 + cos^2 - 1| = {worst:e}"
    );
    println!("max |sin^2 + cos^2 - 1| = {worst:e}");
}

#[test]
fn special_values() {
    // zeros: the sign of zero is kept by sin
    assert!(same(sin_cos(0.0).0, 0.0) && sin_cos(0.0).1 == 1.0);
    assert!(same(sin_cos(-0.0).0, -0.0) && sin_cos(-0.0).1 == 1.0);
    // tiny and subnormal x: sin x = x, cos x = 1
    for x in [1e-300, -1e-300, 1e-20, f64::MIN_POSITIVE, 5e-324, -5e-324] {
        let (s, c) = sin_cos(x);
        assert!(same(s, x) && c == 1.0, "sin_cos({x:e}) = ({s:e}, {c:e})");
    }
    // pi/2, pi: the exact values of the (rounded) arguments, as std gives them
    let (s, c) = sin_cos(std::f64::consts::FRAC_PI_2);
    assert_eq!((s, c), (1.0, 6.123233995736766e-17));
    let (s, c) = sin_cos(std::f64::consts::PI);
    assert_eq!((s, c), (1.2246467991473532e-16, -1.0));
    // multiples of pi/4 up to 64 pi against std
    for j in -256..=256 {
        let x = f64::from(j) * std::f64::consts::FRAC_PI_4;
        let (s, c) = sin_cos(x);
        assert!(
            (s - x.sin()).abs() <= 3e-16 && ulps(s, x.sin()) <= 2,
            "sin({x})"
        );
        assert!(
            (c - x.cos()).abs() <= 3e-16 && ulps(c, x.cos()) <= 2,
            "cos({x})"
        );
    }
    // non-finite: NaN out
    for x in [f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let (s, c) = sin_cos(x);
        assert!(s.is_nan() && c.is_nan(), "sin_cos({x}) = ({s}, {c})");
    }
}

#[test]
fn large_arguments_fall_back_to_std() {
    for x in [
        1_647_100.0,
        -1_647_100.0,
        1e7,
        1e22,
        1e300,
        f64::MAX,
        -f64::MAX,
    ] {
        let (s, c) = sin_cos(x);
        let (s_std, c_std) = x.sin_cos();
        assert!(same(s, s_std) && same(c, c_std), "sin_cos({x:e})");
    }
    // just inside the reduced range the results still agree with std
    for x in [1_647_099.0, -1_647_099.0, 1.6e6 + 0.25] {
        let (s, c) = sin_cos(x);
        assert!(
            ulps(s, x.sin()) <= 2 && ulps(c, x.cos()) <= 2,
            "sin_cos({x:e})"
        );
    }
}
