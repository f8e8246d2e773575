/// `sin_cos` of `N` independent angles at once: `(sin x[i])_i, (cos x[i])_i`,
/// bit for bit equal to calling `sin_cos` on each lane.
///
/// The same steps as `sin_cos` (first Cody-Waite round, fdlibm kernels, quadrant
/// k mod 4), written as straight-line loops over `[f64; N]` without branches or
/// table look-ups, so that LLVM runs the lanes side by side in SIMD registers (2
/// lanes with the baseline x86-64 SSE2) and the `N` dependency chains overlap.
/// The quadrant is selected with bit masks (swap sin and cos for odd k, flip the
/// sign bit for k mod 4 = 2, 3 in sin and 1, 2 in cos), which gives the same values
/// as `sin_cos`'s multiplications by 0 and +-1 because `s != 0` whenever the first
/// round suffices and `x != 0`.
///
/// Two rare cases go lane by lane through `sin_cos`: some lane outside the medium
/// range (`|x| >= 2^20 * pi/2`, infinite or NaN), or some lane so close to a
/// multiple of pi/2 that the first round cancels by more than 16 binary orders of
/// magnitude and needs the second or third round.
///
/// Always inlined: as a call, the angles and the results went through memory
/// (about 20 moves a call).
#[inline(always)]
pub(crate) fn sin_cos_n<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    use fdlibm::{INV_PIO2, MEDIUM_MAX, PIO2_1, PIO2_1T, TOINT};

    /// The exponent field of an f64.
    const EXP_MASK: u64 = 0x7ff << 52;
    /// `sin_cos`'s second-round test `ex - ey > 16` on the biased exponent fields.
    const ROUND2_GAP: u64 = 16 << 52;

    let lane_by_lane = |x: [f64; N]| {
        let (mut sin, mut cos) = ([0.0; N], [0.0; N]);
        for i in 0..N {
            (sin[i], cos[i]) = sin_cos(x[i]);
        }
        (sin, cos)
    };
    // `&` rather than `&&` over the lanes: one combined test, no early exit.
    let medium = x.iter().fold(true, |all, v| all & (v.abs() < MEDIUM_MAX));
    if !medium {
        return lane_by_lane(x);
    }

    // First round of the Cody-Waite reduction, as in `sin_cos`.
    let (mut q, mut y0, mut y1) = ([0u64; N], [0.0; N], [0.0; N]);
    let mut cancelled = false;
    for i in 0..N {
        let t = x[i] * INV_PIO2 + TOINT;
        q[i] = t.to_bits();
        let k = t - TOINT;
        let r = x[i] - k * PIO2_1; // exact
        let w = k * PIO2_1T;
        y0[i] = r - w;
        y1[i] = (r - y0[i]) - w;
        // ex - ey > 16 with both fields below 2^11 << 52: compare as integers.
        let ex = x[i].to_bits() & EXP_MASK;
        let ey = y0[i].to_bits() & EXP_MASK;
        cancelled |= ex > ey + ROUND2_GAP;
    }
    if cancelled {
        return lane_by_lane(x);
    }

    let (mut sin, mut cos) = ([0.0; N], [0.0; N]);
    for i in 0..N {
        let (s, c) = fdlibm::kernels(y0[i], y1[i]);
        let (s, c) = (s.to_bits(), c.to_bits());
        // All ones when k is odd: sin takes c and cos takes s.
        let odd = 0u64.wrapping_sub(q[i] & 1);
        let sin_bits = (c & odd) | (s & !odd);
        let cos_bits = (s & odd) | (c & !odd);
        // Bit 1 of k (k mod 4 = 2, 3) negates sin; bit 1 of k + 1 (1, 2) negates cos.
        sin[i] = f64::from_bits(sin_bits ^ ((q[i] & 2) << 62));
        cos[i] = f64::from_bits(cos_bits ^ ((q[i].wrapping_add(1) & 2) << 62));
    }
    (sin, cos)
}
