//! Scaling by powers of two, which is exact in floating point (short of subnormal
//! results): a linear system scaled this way has the same solution, digit for digit,
//! and sums of squares scaled this way neither under- nor overflow.

/// The exponent `k` that brings `s` within a factor of about 1.4 of 1 (`s 2^k` near 1),
/// or 0 when `s` is already within `2^within` of 1, is 0 or is not finite.
pub fn exponent_to_unit(s: f64, within: i32) -> i32 {
    if !(s.is_finite() && s > 0.0) {
        return 0;
    }
    let e = s.log2();
    if e.abs() <= within as f64 {
        0
    } else {
        -(e.round() as i32)
    }
}

/// Two finite factors whose product is `2^k` (`2^k` alone overflows past `k = 1023`).
pub fn factors(k: i32) -> [f64; 2] {
    let half = k / 2;
    [2f64.powi(half), 2f64.powi(k - half)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exponent_brings_a_value_near_one_and_leaves_moderate_ones() {
        for s in [1e-200, 3.7e-100, 2.5e150, 1.7e300, 5e-324, 1.7e308] {
            let k = exponent_to_unit(s, 64);
            let [a, b] = factors(k);
            let scaled = s * a * b;
            assert!(
                (0.7..1.42).contains(&scaled),
                "{s:e}: 2^{k} gives {scaled:e}"
            );
        }
        for s in [
            1.0,
            2e9,
            1e-15,
            2f64.powi(64),
            2f64.powi(-64),
            0.0,
            f64::NAN,
            f64::INFINITY,
        ] {
            assert_eq!(exponent_to_unit(s, 64), 0, "{s:e}");
        }
        assert_eq!(exponent_to_unit(2f64.powi(65), 64), -65);
    }

    #[test]
    fn a_power_of_two_scales_exactly_both_ways() {
        let [a, b] = factors(-700);
        let [c, d] = factors(700);
        for x in [0.1, 1.0 / 3.0, -7.25e-3, 123456.789] {
            let there = x * a * b;
            assert!(there != 0.0 && there.is_normal());
            assert_eq!(there * c * d, x);
            assert_eq!(x * 2f64.powi(-30) * 2f64.powi(30), x);
        }
    }
}
