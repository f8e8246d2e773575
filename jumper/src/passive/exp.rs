//! `exp` of several independent arguments at once, for the ligament torques
//! (six exponentials per right-hand side, about a fifth of a simulation's
//! instructions through the C library's `exp`).
//!
//! The algorithm is fdlibm's `e_exp.c` (Sun Microsystems, 1993; the same in
//! FreeBSD's and musl's libm), whose error is below 1 ulp:
//!
//! 1. reduce `x = k ln2 + r`, `|r| <= ln2 / 2`, with `ln2` split in a high
//!    part of 32 significant bits (so `k ln2_hi` is exact for `|k| < 2^21`)
//!    and a low part: `hi = x - k ln2_hi`, `lo = k ln2_lo`, `r = hi - lo`;
//! 2. `exp(r) = 1 + r + r c / (2 - c)` with `c = r - r^2 R(r^2)`, `R` the
//!    degree-5 minimax polynomial P1..P5 of `(r (e^r + 1)/(e^r - 1) - 2)/r^2`,
//!    evaluated as `1 - ((lo - r c / (2 - c)) - hi)` to keep the rounding
//!    small;
//! 3. scale by `2^k` through the exponent bits.
//!
//! Written as straight-line loops over `[f64; N]` without branches or table
//! look-ups (like the generated `sin_cos_n`), so LLVM runs two lanes side by
//! side in SSE2 registers. `k` is rounded to nearest by adding 1.5 2^52
//! (fdlibm truncates `x / ln2 +- 1/2`: the same `k` except at exact ties,
//! where both reductions keep `|r| <= ln2 / 2`). Arguments outside the fast
//! path's range (`|x| >= 708`, where `2^k` would leave the normal numbers, or
//! NaN) go lane by lane through `f64::exp`, which handles overflow to
//! infinity, underflow and NaN.

// The constants are given to fdlibm's 21 digits, more than f64 holds.
#![allow(clippy::excessive_precision)]

/// `ln 2` split for an exact `k ln2_hi` (fdlibm `ln2HI[0]`, `ln2LO[0]`).
const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
/// `1 / ln 2` (fdlibm's `invln2` is the same double).
const INV_LN2: f64 = std::f64::consts::LOG2_E;
/// The minimax coefficients P1..P5 of fdlibm's `e_exp.c`.
const P1: f64 = 1.666_666_666_666_660_190_37e-1;
const P2: f64 = -2.777_777_777_701_559_338_42e-3;
const P3: f64 = 6.613_756_321_437_934_361_17e-5;
const P4: f64 = -1.653_390_220_546_525_153_90e-6;
const P5: f64 = 4.138_136_797_057_238_460_39e-8;
/// Adding 1.5 2^52 rounds a number of magnitude below 2^51 to an integer,
/// which then sits in the low mantissa bits.
const TOINT: f64 = 6_755_399_441_055_744.0;
/// Largest `|x|` of the fast path: `|k| <= 1022`, so `2^k` and the result
/// (`2^k exp(r)` with `exp(r)` in [0.7, 1.42]) are normal numbers.
const FAST_MAX: f64 = 708.0;
/// IEEE 754 double exponent bias and the position of the exponent field.
const EXP_BIAS: i64 = 1023;
const MANTISSA_BITS: u32 = 52;

/// `exp(x[i])` for every lane, each within 1 ulp of the exact value.
#[inline]
pub(crate) fn exp_n<const N: usize>(x: [f64; N]) -> [f64; N] {
    // `&` rather than `&&` over the lanes: one combined test, no early exit.
    let fast = x.iter().fold(true, |all, v| all & (v.abs() < FAST_MAX));
    if !fast {
        return x.map(f64::exp);
    }
    let mut out = [0.0; N];
    for i in 0..N {
        let t = x[i] * INV_LN2 + TOINT;
        let kf = t - TOINT;
        // k in two's complement from the low mantissa bits of t.
        let k = (t.to_bits() as i64).wrapping_sub(TOINT.to_bits() as i64);
        let hi = x[i] - kf * LN2_HI;
        let lo = kf * LN2_LO;
        let r = hi - lo;
        let r2 = r * r;
        let c = r - r2 * (P1 + r2 * (P2 + r2 * (P3 + r2 * (P4 + r2 * P5))));
        let y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi);
        let scale = f64::from_bits(((k + EXP_BIAS) as u64) << MANTISSA_BITS);
        out[i] = y * scale;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::exp_n;

    /// Distance in units in the last place between two finite positives.
    fn ulps(a: f64, b: f64) -> u64 {
        a.to_bits().abs_diff(b.to_bits())
    }

    /// A reproducible spread of arguments (a linear congruential generator,
    /// Knuth's MMIX constants), uniform in [lo, hi).
    fn arguments(n: usize, lo: f64, hi: f64) -> Vec<f64> {
        let mut s: u64 = 0x2545_f491_4f6c_dd1d;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                lo + (hi - lo) * ((s >> 11) as f64 / (1u64 << 53) as f64)
            })
            .collect()
    }

    #[test]
    fn within_one_ulp_of_the_c_library_over_the_fast_range() {
        // The C library's exp is correctly rounded in nearly all cases, so a
        // result within 1 ulp of it is within about 1.5 ulp of the exact value.
        let mut differ = 0;
        let xs = arguments(200_000, -707.9, 707.9);
        for chunk in xs.chunks_exact(6) {
            let got = exp_n([chunk[0], chunk[1], chunk[2], chunk[3], chunk[4], chunk[5]]);
            for (&x, g) in chunk.iter().zip(got) {
                let d = ulps(g, x.exp());
                assert!(d <= 1, "exp({x:e}) = {g:e}, libm {:e}", x.exp());
                differ += (d > 0) as usize;
            }
        }
        // fdlibm rounds less carefully than the C library (below 1 ulp
        // against about 0.5): measured here, 9.7 % of the arguments differ
        // by one ulp, the others agree bit for bit.
        assert!(differ < xs.len() / 5, "{differ} of {} differ", xs.len());
    }

    #[test]
    fn small_and_special_arguments() {
        // Near zero, at the range edge of the reduction, and the ligament
        // torques' typical exponents (rate * (q - angle) of a few units).
        for x in [
            0.0,
            -0.0,
            1e-300,
            -1e-20,
            0.346_573_590_279_972_6,
            1.0,
            -3.3,
            11.7,
            -51.9,
        ] {
            let got = exp_n([x])[0];
            assert!(ulps(got, x.exp()) <= 1, "exp({x:e}) = {got:e}");
        }
        assert_eq!(exp_n([0.0])[0], 1.0);
    }

    #[test]
    fn outside_the_fast_range_every_lane_is_the_c_library_value() {
        // One lane out of range sends the whole call lane by lane.
        let got = exp_n([800.0, -800.0, 1.0, f64::NAN, -745.5, 709.7]);
        assert_eq!(got[0], f64::INFINITY);
        assert_eq!(got[1], 0.0);
        assert_eq!(got[2], 1f64.exp());
        assert!(got[3].is_nan());
        assert_eq!(got[4], (-745.5f64).exp());
        assert_eq!(got[5], 709.7f64.exp());
        assert_eq!(exp_n([f64::NEG_INFINITY])[0], 0.0);
    }
}
