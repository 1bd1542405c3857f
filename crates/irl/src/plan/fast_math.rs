//! exp and ln for the planners' inner loops, branch-free so that a loop over a block of
//! numbers vectorises (libm's are calls, one number at a time). Both are accurate to a few
//! ulp on the ranges the planners use them on, far inside the 1e-9 the references ask for.

/// e^x for x ≤ 0 (used on Q − max Q and V − max V), relative error below 1e-15 for
/// x ≥ −708; 0 below (and for −∞).
#[inline(always)]
pub fn exp_fast(x: f64) -> f64 {
    const LN2_HI: f64 = 0.693_147_180_369_123_8;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    const INV_LN2: f64 = std::f64::consts::LOG2_E;
    // Round to nearest by the 1.5·2^52 shift: `f64::round` is a libm call on baseline x86-64
    // (no SSE4.1) and would stop the loop from vectorising.
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let xc = x.max(-708.0);
    let shifted = xc * INV_LN2 + SHIFT;
    let k = shifted - SHIFT;
    // k as an integer from the low bits of `shifted` (an `as i64` would not vectorise).
    let ki = (shifted.to_bits() as i64).wrapping_sub(SHIFT.to_bits() as i64);
    let r = (xc - k * LN2_HI) - k * LN2_LO;
    // Taylor to degree 13 on |r| ≤ ln2 / 2: truncation < 4e-18 relative.
    let mut p = 1.0 / 6_227_020_800.0;
    p = p * r + 1.0 / 479_001_600.0;
    p = p * r + 1.0 / 39_916_800.0;
    p = p * r + 1.0 / 3_628_800.0;
    p = p * r + 1.0 / 362_880.0;
    p = p * r + 1.0 / 40_320.0;
    p = p * r + 1.0 / 5_040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    let scale = f64::from_bits(((ki + 1023) as u64) << 52);
    let y = p * scale;
    if x < -708.0 { 0.0 } else { y }
}

/// ln x for a positive normal x (≥ 2.2e-308; the planners call it on sums in [1, A] and on
/// backed-up sums above 1e-280), absolute error below 4e-16 · max(1, |ln x|).
#[inline(always)]
pub fn ln_fast(x: f64) -> f64 {
    const LN2_HI: f64 = 0.693_147_180_369_123_8;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    const TWO52: f64 = 4_503_599_627_370_496.0;
    let bits = x.to_bits();
    let biased = (bits >> 52) & 0x7ff;
    // x = 2^e · f with f in [1, 2), then f in [√½, √2) so that |s| below is ≤ 0.172.
    let f = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    let big = f > std::f64::consts::SQRT_2;
    let f = if big { 0.5 * f } else { f };
    // The exponent as a float without an integer conversion (none in SSE2 for 64 bits).
    let e = (f64::from_bits(0x4330_0000_0000_0000 | biased) - (TWO52 + 1023.0))
        + if big { 1.0 } else { 0.0 };
    // ln f = 2 atanh s = 2 (s + s³/3 + s⁵/5 + …), s = (f − 1)/(f + 1): truncated after
    // s^23, below 1e-18 relative for s² ≤ 0.0295.
    let s = (f - 1.0) / (f + 1.0);
    let s2 = s * s;
    let mut p = 1.0 / 23.0;
    p = p * s2 + 1.0 / 21.0;
    p = p * s2 + 1.0 / 19.0;
    p = p * s2 + 1.0 / 17.0;
    p = p * s2 + 1.0 / 15.0;
    p = p * s2 + 1.0 / 13.0;
    p = p * s2 + 1.0 / 11.0;
    p = p * s2 + 1.0 / 9.0;
    p = p * s2 + 1.0 / 7.0;
    p = p * s2 + 1.0 / 5.0;
    p = p * s2 + 1.0 / 3.0;
    let ln_f = 2.0 * s + 2.0 * s * (s2 * p);
    e * LN2_HI + (e * LN2_LO + ln_f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_fast_is_accurate() {
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            let x = -700.0 * (i as f64 / 200_000.0);
            let (a, b) = (exp_fast(x), x.exp());
            worst = worst.max(((a - b) / b).abs());
        }
        assert!(worst < 1e-15, "{worst}");
        assert_eq!(exp_fast(0.0), 1.0);
        assert_eq!(exp_fast(-800.0), 0.0);
        assert_eq!(exp_fast(f64::NEG_INFINITY), 0.0);
    }

    #[test]
    fn ln_fast_is_accurate() {
        // Dense on [1, 64] (softmax sums), then log-spaced over the normal range.
        let mut worst = 0.0f64;
        let mut check = |x: f64| {
            let (a, b) = (ln_fast(x), x.ln());
            worst = worst.max((a - b).abs() / b.abs().max(1.0));
        };
        for i in 0..200_000 {
            check(1.0 + 63.0 * (i as f64 / 200_000.0));
        }
        for i in 0..200_000 {
            check(10f64.powf(-307.0 + 614.0 * (i as f64 / 200_000.0)));
        }
        for x in [
            1.0,
            2.0,
            0.5,
            f64::MIN_POSITIVE,
            f64::MAX,
            1.0 + f64::EPSILON,
        ] {
            check(x);
        }
        assert!(worst < 4e-16, "{worst}");
        assert_eq!(ln_fast(1.0), 0.0);
    }
}
