//! Live monitoring of a certified calibration once it serves: realized returns fed back for
//! served predictions give scores |G - V| / max(sigma, 1e-6), as the certification's, and
//!
//! - their **coverage** (the share inside the served interval), with a Clopper-Pearson interval;
//! - a **conformal test martingale** (Vovk, Nouretdinov and Gammerman 2003; Vovk 2021,
//!   "Testing randomness online"): each feedback score gets the smoothed conformal p-value of
//!   its rank among the calibration scores and every earlier feedback score. While the scores
//!   of the calibration and of the feedback are exchangeable (the world is the one certified),
//!   these p-values are independent and uniform, and a product of bets on them is a
//!   non-negative martingale of mean 1: by Ville's inequality it ever reaches 1/delta with
//!   probability at most delta. Crossing [`ALARM_LEVEL`] rejects exchangeability at level 1%,
//!   however often it is looked at.
//!
//! The bets are the power betting functions eps * p^(eps - 1) (large when p is small: scores
//! larger than certified, the intervals too narrow) and their mirror eps * (1 - p)^(eps - 1)
//! (scores smaller: intervals wider than they need), averaged over a grid of eps with equal
//! weights. A mixture of test martingales is a test martingale, so the grid costs no validity.

use serde::{Deserialize, Serialize};

/// The martingale's alarm: 1 / delta for delta = 0.01.
pub const ALARM_LEVEL: f64 = 100.0;

/// The exponents eps of the power bets: (k + 1/2) / EPSILONS for k < EPSILONS.
const EPSILONS: usize = 10;

/// The smoothed conformal p-value of a score among `bag` earlier ones, of which `greater` are
/// larger and `equal` equal: (greater + u (equal + 1)) / (bag + 1), u uniform in [0, 1).
pub fn p_value(greater: usize, equal: usize, bag: usize, u: f64) -> f64 {
    (greater as f64 + u * (equal as f64 + 1.0)) / (bag as f64 + 1.0)
}

/// The log-wealth of each bet of the mixture (one per eps and direction), from 0 (wealth 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Martingale {
    log_wealth: Vec<f64>,
}

impl Default for Martingale {
    fn default() -> Self {
        Martingale {
            log_wealth: vec![0.0; 2 * EPSILONS],
        }
    }
}

impl Martingale {
    /// Bets on one p-value.
    pub fn update(&mut self, p: f64) {
        // Floored: a p of 0 (u = 0 with no larger score) would make a bet infinite.
        let (low, high) = (p.max(f64::MIN_POSITIVE), (1.0 - p).max(f64::MIN_POSITIVE));
        for (k, pair) in self.log_wealth.chunks_exact_mut(2).enumerate() {
            let eps = (k as f64 + 0.5) / EPSILONS as f64;
            pair[0] += eps.ln() + (eps - 1.0) * low.ln();
            pair[1] += eps.ln() + (eps - 1.0) * high.ln();
        }
    }

    /// The mixture's value: the mean wealth of its bets.
    pub fn value(&self) -> f64 {
        self.log_value().exp()
    }

    /// log of [`Martingale::value`], computed without overflow.
    pub fn log_value(&self) -> f64 {
        let top = self
            .log_wealth
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let sum: f64 = self.log_wealth.iter().map(|w| (w - top).exp()).sum();
        top + (sum / self.log_wealth.len() as f64).ln()
    }

    pub fn alarms(&self) -> bool {
        self.log_value() >= ALARM_LEVEL.ln()
    }
}

/// A uniform draw in [0, 1) seeded by `bytes` (up to 32 of them: a feedback's numbers), so
/// that the smoothing of ties is the same whenever the same feedback is replayed.
pub fn uniform_from(bytes: &[u8]) -> f64 {
    use rand::{Rng, SeedableRng};
    let mut seed = [0u8; 32];
    for (i, b) in bytes.iter().enumerate() {
        seed[i % 32] ^= *b;
    }
    rand_chacha::ChaCha8Rng::from_seed(seed).random::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// p-values of exchangeable scores against a growing bag, fed to a fresh martingale.
    fn run(calibration: &[f64], feedback: &[f64], rng: &mut rand_chacha::ChaCha8Rng) -> Martingale {
        let mut bag: Vec<f64> = calibration.to_vec();
        let mut martingale = Martingale::default();
        for &s in feedback {
            let greater = bag.iter().filter(|&&b| b > s).count();
            let equal = bag.iter().filter(|&&b| b == s).count();
            martingale.update(p_value(greater, equal, bag.len(), rng.random()));
            bag.push(s);
        }
        martingale
    }

    /// Under exchangeability the alarm is rare (at most 1% by Ville; here 0 or 1 of 200
    /// sequences); scores from a shifted distribution raise it within a few hundred.
    #[test]
    fn the_alarm_is_rare_under_exchangeability_and_quick_under_a_shift() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let draw = |shift: f64, n: usize, rng: &mut rand_chacha::ChaCha8Rng| {
            (0..n)
                .map(|_| (rng.random::<f64>() * 2.0 - 1.0).abs() * shift)
                .collect::<Vec<_>>()
        };
        let mut false_alarms = 0;
        for _ in 0..200 {
            let calibration = draw(1.0, 200, &mut rng);
            let feedback = draw(1.0, 300, &mut rng);
            false_alarms += usize::from(run(&calibration, &feedback, &mut rng).alarms());
        }
        assert!(false_alarms <= 4, "{false_alarms} of 200");
        for shift in [1.5, 0.5] {
            let calibration = draw(1.0, 200, &mut rng);
            let feedback = draw(shift, 300, &mut rng);
            let martingale = run(&calibration, &feedback, &mut rng);
            assert!(martingale.alarms(), "shift {shift}: {}", martingale.value());
        }
    }

    #[test]
    fn the_martingale_starts_at_one_and_p_values_count_ranks() {
        assert!((Martingale::default().value() - 1.0).abs() < 1e-12);
        assert_eq!(p_value(0, 0, 0, 0.25), 0.25);
        assert_eq!(p_value(3, 1, 9, 0.5), 0.4);
        assert_eq!(uniform_from(b"abc"), uniform_from(b"abc"));
        assert_ne!(uniform_from(b"abc"), uniform_from(b"abd"));
    }
}
