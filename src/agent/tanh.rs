//! A float32 tanh that the compiler vectorises: the networks' hidden activation.
//!
//! The backends' tanh calls libm's scalar `tanhf` (through `expm1f`) once per element. On
//! these 64-wide networks that was about 30% of a training run's time: more than all the
//! matrix products. This is the rational approximation Eigen uses for float tanh (a degree
//! 13/6 minimax fit on the clamped input), written branch-free so that it compiles to SIMD.
//! Its error against the exact tanh is at most 6 ulp below |x| = 4 and 5e-7 anywhere (the tests check it over the
//! whole float range).

/// Beyond this |x| the float32 tanh is within 3e-7 of +-1, and the fit would leave [-1, 1].
const CLAMP: f32 = 7.905_311;
/// Below this |x|, tanh(x) rounds to x in float32.
const TINY: f32 = 0.000_4;

// Numerator (odd) and denominator (even) coefficients, lowest degree first.
const ALPHA: [f32; 7] = [
    4.893_524_6e-3,
    6.372_619_3e-4,
    1.485_722_4e-5,
    5.122_297e-8,
    -8.604_672e-11,
    2.000_188e-13,
    -2.760_768_5e-16,
];
const BETA: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347_1e-4, 1.198_258_4e-6];

/// tanh(x), to 6 ulp (5e-7 absolute).
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    let clamped = x.clamp(-CLAMP, CLAMP);
    let x2 = clamped * clamped;
    let mut p = ALPHA[6];
    for &a in ALPHA[..6].iter().rev() {
        p = p * x2 + a;
    }
    let mut q = BETA[3];
    for &b in BETA[..3].iter().rev() {
        q = q * x2 + b;
    }
    let fit = clamped * p / q;
    if x.abs() < TINY { x } else { fit }
}

/// tanh of every element, in place; compiled again for AVX2 and for AVX-512 and chosen at run
/// time by what the CPU has (eight or sixteen lanes instead of four: the same operations in
/// the same order, so the same bits either way).
#[multiversion::multiversion(targets("x86_64+avx2+avx512f", "x86_64+avx2"))]
pub fn tanh_in_place(xs: &mut [f32]) {
    for x in xs {
        *x = tanh(*x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place of the exact value.
    fn ulps(approx: f32, exact: f64) -> f64 {
        let exact32 = exact as f32;
        let ulp = (f32::from_bits(exact32.abs().to_bits() + 1) - exact32.abs()) as f64;
        (approx as f64 - exact).abs() / ulp
    }

    /// The loop's copy this CPU runs (AVX2 or AVX-512 where it has them) gives the scalar
    /// function's bits: a training run is the same on any x86-64 CPU.
    #[test]
    fn the_loop_gives_the_scalar_bits() {
        let mut xs: Vec<f32> = (0..200_000)
            .map(|i| (i as f32 - 100_000.0) * 1e-4)
            .chain([0.0, -0.0, 3e-4, -5e-4, 7.9, -8.0, f32::MAX, f32::MIN])
            .collect();
        let scalar: Vec<u32> = xs.iter().map(|&x| tanh(x).to_bits()).collect();
        tanh_in_place(&mut xs);
        let looped: Vec<u32> = xs.iter().map(|x| x.to_bits()).collect();
        assert!(looped == scalar);
    }

    #[test]
    fn within_a_few_ulp_of_the_exact_tanh_everywhere() {
        // Every 97th float32 bit pattern of the positive finite range, and its negation.
        let (mut worst_ulps, mut worst_abs) = (0.0f64, 0.0f64);
        let mut bits = 0u32;
        while bits < f32::MAX.to_bits() {
            for x in [f32::from_bits(bits), -f32::from_bits(bits)] {
                let exact = (x as f64).tanh();
                let got = tanh(x);
                assert!((-1.0..=1.0).contains(&got), "tanh({x}) = {got}");
                assert_eq!(got.signum(), x.signum(), "sign at {x}");
                worst_abs = worst_abs.max((got as f64 - exact).abs());
                // Relative accuracy matters where tanh is not saturated.
                if x.abs() < 4.0 {
                    worst_ulps = worst_ulps.max(ulps(got, exact));
                }
            }
            bits += 97;
        }
        // Measured: 5.4 ulp (near x = 3.73) and 4.4e-7 (near x = 5.96, where tanh rounds to 1 - 1.3e-5).
        assert!(worst_ulps <= 6.0, "worst error {worst_ulps} ulp");
        assert!(worst_abs <= 5e-7, "worst absolute error {worst_abs}");
    }

    #[test]
    fn odd_and_saturating() {
        for x in [0.0f32, 1e-6, 0.3, 1.0, 2.5, 7.0, 9.0, 1e30, f32::INFINITY] {
            assert_eq!(tanh(-x), -tanh(x));
        }
        assert_eq!(tanh(f32::INFINITY), tanh(CLAMP));
        assert_eq!(tanh(1e-6), 1e-6);
    }
}
