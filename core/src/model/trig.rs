//! `sin θ` and `cos θ` of the body's pitch angle at every stage of the time-periodic field, inline.
//!
//! libm's `sincos` is a call, and a call in the middle of the field makes the compiler keep every value
//! it holds in memory across it (the C calling convention saves no floating-point register): measured, the
//! call cost more than the arithmetic it stands for. This is the same function as straight-line code
//! the compiler can interleave with the aerodynamics: Cody–Waite reduction by `π/2` in three parts, then the
//! Taylor series of `sin` and `cos` on `[−π/4, π/4]` (through `y¹⁷` and `y¹⁶`, whose next terms are below
//! 1e-19 there) evaluated by Estrin's scheme, and the quadrant. Within 2 units in the last place of the
//! correctly rounded values for `|x| ≤ 1e5` (the test below; the domain of `θ` is `|θ| ≤ 1e3`), and the same
//! bits on every machine (no fused multiply-adds, no CPU-dependent dispatch); beyond that range, and for
//! non-finite input, libm's.

/// `π/2` in three parts: 33, 33 and 53 significant bits (the first two multiply a quadrant count below
/// 2²⁰ exactly).
const PIO2: [f64; 3] = [1.5707963267341256, 6.077100506303966e-11, 2.0222662487959506e-21];
const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;

/// `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if !reduces(x) {
        return outside(x);
    }
    reduced(x)
}

/// Whether [`reduced`] is [`sin_cos`] at `x` (not NaN, `|x| ≤ 1e5`).
#[inline(always)]
pub(crate) fn reduces(x: f64) -> bool {
    x.abs() <= 1e5
}

/// The reduction and the polynomials, branch-free, so that the compiler can take many numbers side by
/// side in vector registers: [`sin_cos`] where [`reduces`], a meaningless pair elsewhere.
#[inline(always)]
pub(crate) fn reduced(x: f64) -> (f64, f64) {
    reduced_in::<false>(x)
}

/// [`sin_cos`] with each multiply and add of the polynomials fused (one rounding instead of two): what
/// the batch's vector lanes compute, where the CPU fuses them in one instruction. Correctly rounded fused
/// operations are the same bits on every CPU (one without them computes them in software, slowly), but
/// not the bits of [`sin_cos`]: the two differ by rounding (the test below).
#[inline(always)]
pub(crate) fn sin_cos_fused(x: f64) -> (f64, f64) {
    if !reduces(x) {
        return outside(x);
    }
    reduced_in::<true>(x)
}

/// [`reduced`] with the fused polynomials of [`sin_cos_fused`].
#[inline(always)]
pub(crate) fn reduced_fused(x: f64) -> (f64, f64) {
    reduced_in::<true>(x)
}

/// [`reduced`] (`FUSED` false) or its fused form ([`sin_cos_fused`]).
#[inline(always)]
fn reduced_in<const FUSED: bool>(x: f64) -> (f64, f64) {
    // `a b + c`, as one fused operation or as two; unfused, the sums below are those written term by term
    // (a product and a sum of two numbers commute exactly).
    let madd = |a: f64, b: f64, c: f64| if FUSED { a.mul_add(b, c) } else { a * b + c };
    // The quadrant count n and y = x − n π/2 in [−π/4, π/4] (to a few ulps of y near the boundary).
    // Rounded to the nearest whole number by adding and taking away 1.5 · 2⁵² (exact for |x 2/π| < 2⁵¹;
    // `round_ties_even` is a libm call on the baseline x86-64 target). The sum's low mantissa bits are
    // `n + 2⁵¹`, so its last two are the quadrant `n mod 4`, read without a conversion to an integer
    // (which vector registers lack for 64-bit numbers before AVX-512).
    const SHIFT: f64 = 6755399441055744.0;
    let big = madd(x, TWO_OVER_PI, SHIFT);
    let quadrant = big.to_bits() & 3;
    let n = big - SHIFT;
    let y = madd(-n, PIO2[2], madd(-n, PIO2[1], madd(-n, PIO2[0], x)));
    let z = y * y;
    let (z2, z4) = (z * z, z * z * (z * z));
    // sin y = y + y z P(z), P(z) = Σ (−1)^k z^(k−1) / (2k+1)!, k = 1..8.
    const S: [f64; 8] = [
        -1.0 / 6.0,
        1.0 / 120.0,
        -1.0 / 5040.0,
        1.0 / 362880.0,
        -1.0 / 39916800.0,
        1.0 / 6227020800.0,
        -1.0 / 1307674368000.0,
        1.0 / 355687428096000.0,
    ];
    let p = madd(
        z4,
        madd(z2, madd(S[7], z, S[6]), madd(S[5], z, S[4])),
        madd(z2, madd(S[3], z, S[2]), madd(S[1], z, S[0])),
    );
    let s = madd(y * z, p, y);
    // cos y = 1 − z/2 + z² Q(z), Q(z) = Σ (−1)^k z^(k−2) / (2k)!, k = 2..8; the leading 1 − z/2 is
    // added with its rounding error carried, as the difference of two nearby numbers.
    const C: [f64; 7] = [
        1.0 / 24.0,
        -1.0 / 720.0,
        1.0 / 40320.0,
        -1.0 / 3628800.0,
        1.0 / 479001600.0,
        -1.0 / 87178291200.0,
        1.0 / 20922789888000.0,
    ];
    let q = madd(z4, madd(z2, C[6], madd(C[5], z, C[4])), madd(z2, madd(C[3], z, C[2]), madd(C[1], z, C[0])));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c = w + madd(z2, q, (1.0 - w) - hz);
    // Quadrant 0: (s, c); 1: (c, −s); 2: (−s, −c); 3: (−c, s). Odd quadrants swap, 2 and 3 negate the sine,
    // 1 and 2 the cosine: selections and sign flips on the bits.
    let swap = (quadrant & 1).wrapping_neg();
    let (sb, cb) = (s.to_bits(), c.to_bits());
    let sign_s = (quadrant >> 1) << 63;
    let sign_c = ((quadrant ^ (quadrant >> 1)) & 1) << 63;
    (f64::from_bits(((cb & swap) | (sb & !swap)) ^ sign_s), f64::from_bits(((sb & swap) | (cb & !swap)) ^ sign_c))
}

/// libm's, for what [`sin_cos`] does not reduce (kept off the field's path).
#[cold]
#[inline(never)]
fn outside(x: f64) -> (f64, f64) {
    x.sin_cos()
}

#[cfg(test)]
mod tests {
    use super::{sin_cos, sin_cos_fused};

    /// Distance in units in the last place of `b`, those of `2⁻¹⁰` for `|b|` below it: near a zero of sin
    /// or cos an absolute error is what the reduction can promise (the argument itself is known only to an
    /// ulp of itself), and only there.
    fn ulps(a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        let m = b.abs().max(1.0 / 1024.0);
        (a - b).abs() / (f64::from_bits(m.to_bits() + 1) - m)
    }

    #[test]
    fn within_two_ulps_of_libm_across_the_range() {
        // libm (glibc) is correctly rounded to well under an ulp here; its own error is in the bound.
        let mut worst: f64 = 0.0;
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        for i in 0..400_000 {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            let unit = (rng >> 11) as f64 / (1u64 << 53) as f64;
            // Near hover (θ ≈ π/2), across the domain, and out to the reduction's limit.
            let x = match i % 3 {
                0 => 1.2 + 0.8 * unit,
                1 => (unit - 0.5) * 2e3,
                _ => (unit - 0.5) * 2e5,
            };
            let (s0, c0) = x.sin_cos();
            for (s, c) in [sin_cos(x), sin_cos_fused(x)] {
                worst = worst.max(ulps(s, s0).max(ulps(c, c0)));
            }
        }
        eprintln!("worst {worst} ulps (unfused and fused)");
        assert!(worst <= 2.0, "worst {worst} ulps");
    }

    #[test]
    fn quadrants_signs_and_the_edges() {
        for (x, s, c) in [(0.0, 0.0, 1.0), (std::f64::consts::FRAC_PI_2, 1.0, 0.0), (std::f64::consts::PI, 0.0, -1.0)] {
            let (a, b) = sin_cos(x);
            assert!((a - s).abs() < 1e-15 && (b - c).abs() < 1e-15, "{x}: {a} {b}");
        }
        assert!(sin_cos(f64::NAN).0.is_nan() && sin_cos(f64::INFINITY).1.is_nan());
        assert_eq!(sin_cos(3e5), 3e5f64.sin_cos());
        assert_eq!(sin_cos_fused(3e5), 3e5f64.sin_cos());
        assert!(sin_cos_fused(f64::NAN).0.is_nan());
    }
}
