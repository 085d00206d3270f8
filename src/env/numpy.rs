//! NumPy's scalar float semantics where they differ from the obvious Rust: the envs use these to
//! round exactly as Gymnasium does.

use std::hint::black_box;

/// `x ** 2` on a NumPy float64 scalar (or a Python float). NumPy calls the C library's `pow`, and
/// glibc's `pow(x, 2)` is not always the correctly rounded `x * x` (about one value in a thousand
/// differs by an ulp). LLVM rewrites `powf(x, 2.0)` with a constant exponent into `x * x`, so the
/// exponent is hidden from the optimiser to keep the real `pow` call.
pub(super) fn square(x: f64) -> f64 {
    x.powf(black_box(2.0))
}

/// `x ** 2` on a NumPy float32 scalar: `powf`, for the same reason as [`square`].
pub(super) fn square_f32(x: f32) -> f32 {
    x.powf(black_box(2.0))
}

/// `a % b` on NumPy floats: the remainder takes the sign of the divisor (Python's rule), unlike
/// Rust's `%`, which is C's `fmod`.
pub(super) fn remainder(a: f64, b: f64) -> f64 {
    let rem = a % b;
    if rem == 0.0 {
        0.0_f64.copysign(b)
    } else if (rem < 0.0) != (b < 0.0) {
        rem + b
    } else {
        rem
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn remainder_follows_the_divisor_sign() {
        assert_eq!(remainder(-1.0, 3.0), 2.0);
        assert_eq!(remainder(1.0, -3.0), -2.0);
        assert_eq!(remainder(7.5, 2.5).to_bits(), 0.0_f64.to_bits());
        assert_eq!(remainder(-7.5, 2.5).to_bits(), 0.0_f64.to_bits());
        assert_eq!(remainder(5.0, 3.0), 2.0);
    }

    #[test]
    fn square_calls_the_c_library_pow() {
        // A value where glibc's pow(x, 2) and x * x differ by one ulp (found with NumPy, which
        // agrees with pow here). If this fails, the platform's pow rounds differently, and
        // bit-exact agreement with NumPy on this machine's kind of libm is lost.
        let x = -0.32498792_f32;
        assert_eq!(square_f32(x), 0.10561715_f32);
        assert_eq!(x * x, 0.10561714_f32);
    }
}
