//! Fixed-point decimal text of numbers for the poses CSV, byte for byte what
//! `format!("{:.N}", x)` writes, without `core::fmt`.
//!
//! The poses CSV has four such numbers per row at 500 Hz; `core::fmt` spends
//! most of a row's time in its general float algorithms (Grisu with a Dragon
//! fallback). The values of a pose are small, so the exact answer is one
//! 128-bit product and a shift: `x = m * 2^e` exactly, and `x * 10^N`
//! rounded half to even (as `core::fmt` rounds) is `(m * 10^N) >> -e` plus
//! the rounding of the shifted-out bits. Magnitudes from [`FAST_LIMIT`] up
//! and non-finite values take `core::fmt` itself.

use std::io::Write as _;

/// Magnitudes below this take the integer path: `x * 10^N < 10^18 < 2^63`
/// for every `N <= 6`.
pub(crate) const FAST_LIMIT: f64 = 1e12;

/// Appends `x` with `decimals` digits after the point (at most 6), exactly as
/// `write!(out, "{:.decimals$}", x)`.
pub(crate) fn push_fixed(out: &mut Vec<u8>, x: f64, decimals: u32) {
    debug_assert!(decimals <= 6);
    let a = x.abs();
    if !a.is_finite() || a >= FAST_LIMIT || decimals > 6 {
        let _ = write!(out, "{:.*}", decimals as usize, x);
        return;
    }
    if x.is_sign_negative() {
        // core::fmt writes the sign of every negative value, -0.0 included
        out.push(b'-');
    }
    let scale = 10u64.pow(decimals);
    let q = scaled_rounded(a, scale);
    push_u64(out, q / scale);
    if decimals > 0 {
        out.push(b'.');
        let frac = q % scale;
        // zero-padded to `decimals` digits
        let mut digits = [b'0'; 6];
        let mut f = frac;
        for d in digits[..decimals as usize].iter_mut().rev() {
            *d = b'0' + (f % 10) as u8;
            f /= 10;
        }
        out.extend_from_slice(&digits[..decimals as usize]);
    }
}

/// `a * scale` rounded to an integer, half to even, for `0 <= a < FAST_LIMIT`
/// and `scale <= 10^6`: exact, as `a` is `mantissa * 2^exponent`.
fn scaled_rounded(a: f64, scale: u64) -> u64 {
    let bits = a.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let fraction = bits & ((1u64 << 52) - 1);
    // subnormals have no implicit bit and the smallest exponent
    let (mantissa, exponent) = if biased == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1u64 << 52), biased - 1075)
    };
    let product = mantissa as u128 * scale as u128;
    if exponent >= 0 {
        // an integer below 10^18 (a < FAST_LIMIT): no rounding
        return (product << exponent) as u64;
    }
    let shift = (-exponent) as u32;
    if shift >= 128 {
        // below 2^-75 * 10^6: far less than half of the last digit
        return 0;
    }
    let q = (product >> shift) as u64;
    let rest = product & ((1u128 << shift) - 1);
    let half = 1u128 << (shift - 1);
    if rest > half || (rest == half && q % 2 == 1) {
        q + 1
    } else {
        q
    }
}

/// Appends the decimal digits of `v`.
pub(crate) fn push_u64(out: &mut Vec<u8>, mut v: u64) {
    let mut digits = [0u8; 20];
    let mut i = digits.len();
    loop {
        i -= 1;
        digits[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    out.extend_from_slice(&digits[i..]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn fixed(x: f64, decimals: u32) -> String {
        let mut v = Vec::new();
        push_fixed(&mut v, x, decimals);
        String::from_utf8(v).unwrap()
    }

    fn check(x: f64) {
        for d in 0..=6 {
            assert_eq!(fixed(x, d), format!("{:.*}", d as usize, x), "{x:e} ({d})");
        }
    }

    #[test]
    fn edge_values_match_core_fmt() {
        for x in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            1.5,
            2.5,
            -2.5,
            // exact ties at 6 and 4 decimals: m / 128 and m / 32
            0.0078125,
            0.0234375,
            -0.0078125,
            0.03125,
            0.09375,
            0.00005,
            0.0000005,
            0.00000049999999999,
            1e-9,
            -1e-9,
            f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            0.999_999_5,
            9.999_999_5,
            999_999.999_999_5,
            FAST_LIMIT,
            -FAST_LIMIT,
            f64::from_bits(FAST_LIMIT.to_bits() - 1),
            1e300,
            f64::MAX,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            std::f64::consts::PI,
            -std::f64::consts::PI,
        ] {
            check(x);
        }
        let mut v = Vec::new();
        for n in [0, 7, 10, 99, 100, 12_345, u64::MAX] {
            v.clear();
            push_u64(&mut v, n);
            assert_eq!(v, n.to_string().as_bytes());
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        #[test]
        fn any_bits_match_core_fmt(bits in any::<u64>()) {
            let x = f64::from_bits(bits);
            for d in 0..=6 {
                prop_assert_eq!(fixed(x, d), format!("{:.*}", d as usize, x));
            }
        }

        #[test]
        fn pose_sized_values_match_core_fmt(x in -20.0f64..20.0, k in -4i32..4) {
            // values like the CSV's: metres, radians, seconds
            let x = x * 10f64.powi(k);
            for d in 0..=6 {
                prop_assert_eq!(fixed(x, d), format!("{:.*}", d as usize, x));
            }
        }

        #[test]
        fn ties_round_half_to_even(m in -4_000_000i64..4_000_000, d in 0u32..=6) {
            // x * 10^d = k + 1/2 with x a binary fraction: x = odd / 2^(d + 1)
            let x = (2 * m + 1) as f64 / 2f64.powi(d as i32 + 1);
            prop_assert_eq!(fixed(x, d), format!("{:.*}", d as usize, x));
        }
    }
}
