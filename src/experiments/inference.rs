//! Statistics for comparing variants over seeds: paired and Welch t-tests with 95% intervals,
//! and the interquartile mean (IQM) with percentile-bootstrap intervals, stratified by env for
//! an aggregate over envs (Agarwal et al. 2021, "Deep RL at the Edge of the Statistical
//! Precipice", whose rliable library computes the same).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use statrs::distribution::{ContinuousCDF, StudentsT};

/// A difference of means, with its 95% interval and two-sided t-test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Difference {
    /// Pairs (paired) or the smaller sample (Welch).
    pub n: usize,
    /// The baseline's mean over the values compared (the pairs, when paired).
    pub baseline: f64,
    /// treatment - baseline.
    pub mean: f64,
    pub low: f64,
    pub high: f64,
    pub t: f64,
    pub p: f64,
}

/// The t-interval and test of a mean `mean` with standard error `se` on `df` degrees of freedom.
fn t_test(n: usize, baseline: f64, mean: f64, se: f64, df: f64) -> Option<Difference> {
    let dist = StudentsT::new(0.0, 1.0, df).ok()?;
    let half = dist.inverse_cdf(0.975) * se;
    let t = if se > 0.0 { mean / se } else { f64::NAN };
    let p = if se > 0.0 {
        2.0 * (1.0 - dist.cdf(t.abs()))
    } else {
        f64::NAN
    };
    Some(Difference {
        n,
        baseline,
        mean,
        low: mean - half,
        high: mean + half,
        t,
        p,
    })
}

/// Paired t-test of `treatment - baseline` over the seeds both have: `(seed, value)` pairs.
/// None with fewer than two pairs.
pub fn paired(baseline: &[(u64, f64)], treatment: &[(u64, f64)]) -> Option<Difference> {
    let pairs: Vec<(f64, f64)> = treatment
        .iter()
        .filter_map(|(seed, t)| {
            let (_, b) = baseline.iter().find(|(s, _)| s == seed)?;
            Some((*b, *t))
        })
        .filter(|(b, t)| b.is_finite() && t.is_finite())
        .collect();
    let n = pairs.len();
    if n < 2 {
        return None;
    }
    let base = pairs.iter().map(|(b, _)| b).sum::<f64>() / n as f64;
    let mean = pairs.iter().map(|(b, t)| t - b).sum::<f64>() / n as f64;
    let var = pairs
        .iter()
        .map(|(b, t)| (t - b - mean).powi(2))
        .sum::<f64>()
        / (n - 1) as f64;
    t_test(n, base, mean, (var / n as f64).sqrt(), (n - 1) as f64)
}

/// Holm's step-down adjustment of the p-values of several comparisons made at once: the
/// i-th smallest is multiplied by (m - i + 1), the results made non-decreasing in that order
/// and capped at 1. It keeps the chance of any false rejection at the level, whatever the
/// dependence between the tests. A NaN (a test that could not be made) stays NaN and does not
/// count among the m.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..p.len()).filter(|&i| !p[i].is_nan()).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let m = order.len();
    let mut adjusted = vec![f64::NAN; p.len()];
    let mut running = 0.0f64;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

/// Welch's t-test of `mean(treatment) - mean(baseline)` for unpaired samples (different
/// implementations share no seeds). None unless both have two values.
pub fn welch(baseline: &[f64], treatment: &[f64]) -> Option<Difference> {
    let moments = |x: &[f64]| {
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        (
            n,
            mean,
            x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0),
        )
    };
    if baseline.len() < 2 || treatment.len() < 2 {
        return None;
    }
    let (n1, m1, v1) = moments(baseline);
    let (n2, m2, v2) = moments(treatment);
    let (a, b) = (v1 / n1, v2 / n2);
    let df = (a + b).powi(2) / (a * a / (n1 - 1.0) + b * b / (n2 - 1.0));
    t_test(
        baseline.len().min(treatment.len()),
        m1,
        m2 - m1,
        (a + b).sqrt(),
        df,
    )
}

/// The interquartile mean: the mean of the values left after cutting floor(n / 4) from each end
/// (scipy's `trim_mean(x, 0.25)`, rliable's IQM). None for no value.
pub fn iqm(values: &[f64]) -> Option<f64> {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if sorted.is_empty() {
        return None;
    }
    sorted.sort_by(f64::total_cmp);
    let cut = sorted.len() / 4;
    let kept = &sorted[cut..sorted.len() - cut];
    Some(kept.iter().sum::<f64>() / kept.len() as f64)
}

/// An estimate with its 95% percentile-bootstrap interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub value: f64,
    pub low: f64,
    pub high: f64,
}

/// Bootstrap resamples: rliable's default (`get_interval_estimates(reps=50000)`).
const RESAMPLES: usize = 50_000;

/// IQM of the pooled runs of several strata (envs), with a 95% interval from the stratified
/// bootstrap: each resample draws every stratum's runs with replacement from that stratum
/// alone, so each env keeps its number of runs. One stratum is the plain bootstrap. The
/// resamples come from a fixed seed: a summary is the same every time it is written.
pub fn iqm_stratified(strata: &[Vec<f64>]) -> Option<Estimate> {
    let strata: Vec<&Vec<f64>> = strata.iter().filter(|s| !s.is_empty()).collect();
    let pooled: Vec<f64> = strata.iter().flat_map(|s| s.iter().copied()).collect();
    let value = iqm(&pooled)?;
    let mut rng = ChaCha8Rng::seed_from_u64(2021);
    let mut estimates: Vec<f64> = (0..RESAMPLES)
        .filter_map(|_| {
            let resample: Vec<f64> = strata
                .iter()
                .flat_map(|s| {
                    (0..s.len())
                        .map(|_| s[rng.random_range(0..s.len())])
                        .collect::<Vec<_>>()
                })
                .collect();
            iqm(&resample)
        })
        .collect();
    estimates.sort_by(f64::total_cmp);
    let at = |p: f64| crate::agent::conformal::percentile(&estimates, p);
    Some(Estimate {
        value,
        low: at(0.025)?,
        high: at(0.975)?,
    })
}

/// The probability of improvement of `x` over `y` (Agarwal et al. 2021): the chance that a
/// run drawn from `x` beats one drawn from `y`, ties counting half (the Mann-Whitney U over
/// n m), with a 95% percentile-bootstrap interval that resamples each side's runs. None
/// unless both have a finite value.
pub fn probability_of_improvement(x: &[f64], y: &[f64]) -> Option<Estimate> {
    let finite = |v: &[f64]| {
        v.iter()
            .copied()
            .filter(|v| v.is_finite())
            .collect::<Vec<_>>()
    };
    let (x, y) = (finite(x), finite(y));
    if x.is_empty() || y.is_empty() {
        return None;
    }
    let beats = |x: &[f64], y: &[f64]| {
        let wins: f64 = x
            .iter()
            .flat_map(|a| {
                y.iter().map(move |b| {
                    if a > b {
                        1.0
                    } else if a == b {
                        0.5
                    } else {
                        0.0
                    }
                })
            })
            .sum();
        wins / (x.len() * y.len()) as f64
    };
    let mut rng = ChaCha8Rng::seed_from_u64(2021);
    let mut draw = |v: &[f64]| -> Vec<f64> {
        (0..v.len())
            .map(|_| v[rng.random_range(0..v.len())])
            .collect()
    };
    let mut estimates: Vec<f64> = (0..RESAMPLES)
        .map(|_| {
            let (rx, ry) = (draw(&x), draw(&y));
            beats(&rx, &ry)
        })
        .collect();
    estimates.sort_by(f64::total_cmp);
    let at = |p: f64| crate::agent::conformal::percentile(&estimates, p);
    Some(Estimate {
        value: beats(&x, &y),
        low: at(0.025)?,
        high: at(0.975)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holm_multiplies_the_smallest_by_m_and_keeps_the_order() {
        // m = 4 (the NaN apart): 0.01 x 4, 0.03 x 3, 0.04 x 2 = 0.08 raised to 0.09 (the order
        // is kept), 0.9 x 1.
        let adjusted = holm(&[0.04, 0.01, f64::NAN, 0.03, 0.9]);
        let want = [0.09, 0.04, f64::NAN, 0.09, 0.9];
        for (got, want) in adjusted.iter().zip(want) {
            assert!(
                (got.is_nan() && want.is_nan()) || (got - want).abs() < 1e-12,
                "{adjusted:?}"
            );
        }
        assert_eq!(holm(&[0.5, 0.6]), [1.0, 1.0]);
        assert!(holm(&[]).is_empty());
    }

    #[test]
    fn a_paired_test_matches_the_textbook_values() {
        // Differences 1, 2, 3, 4, 5: mean 3, sd sqrt(2.5), se 0.7071, t = 4.2426 on 4 df,
        // p = 0.01324, t_0.975(4) = 2.7764 (scipy.stats.ttest_rel, t.ppf).
        let base: Vec<(u64, f64)> = (0..5).map(|s| (s, 10.0)).collect();
        let treat: Vec<(u64, f64)> = (0..5).map(|s| (s, 11.0 + s as f64)).collect();
        let d = paired(&base, &treat).unwrap();
        assert_eq!(d.n, 5);
        assert!((d.mean - 3.0).abs() < 1e-12);
        assert!((d.t - 4.242_640_687).abs() < 1e-6, "{}", d.t);
        assert!((d.p - 0.013_236).abs() < 1e-5, "{}", d.p);
        assert!((d.high - d.mean - 2.776_445 * std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-5);
        // Seeds pair by value, not position; an unpaired seed is left out.
        let shuffled: Vec<(u64, f64)> = treat.iter().rev().copied().chain([(9, 1e9)]).collect();
        assert_eq!(paired(&base, &shuffled), Some(d));
        assert_eq!(paired(&base[..1], &treat[..1]), None);
    }

    #[test]
    fn welch_matches_scipy() {
        // scipy.stats.ttest_ind([1, 2, 3, 4], [2, 4, 6, 8, 10], equal_var=False):
        // t = 2.25144, p = 0.06913 on df = 5.5208.
        let d = welch(&[1.0, 2.0, 3.0, 4.0], &[2.0, 4.0, 6.0, 8.0, 10.0]).unwrap();
        assert!((d.mean - 3.5).abs() < 1e-12);
        assert!((d.t - 2.251_436).abs() < 1e-5, "{}", d.t);
        assert!((d.p - 0.069_134).abs() < 1e-5, "{}", d.p);
    }

    #[test]
    fn the_probability_of_improvement_counts_wins_and_half_ties() {
        // 3 beats 1 and 2, ties 3 (half), loses to 4: (1 + 1 + 0.5 + 0) / 4 for x = [3], and
        // x = [5] beats all four: (2.5 + 4) / 8.
        let p = probability_of_improvement(&[3.0, 5.0], &[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert!((p.value - 6.5 / 8.0).abs() < 1e-12, "{p:?}");
        assert!(
            p.low <= p.value && p.value <= p.high && p.high <= 1.0,
            "{p:?}"
        );
        let sure = probability_of_improvement(&[10.0, 11.0], &[1.0, 2.0]).unwrap();
        assert_eq!((sure.value, sure.low, sure.high), (1.0, 1.0, 1.0));
        assert_eq!(probability_of_improvement(&[], &[1.0]), None);
    }

    #[test]
    fn iqm_trims_a_quarter_from_each_end() {
        assert_eq!(
            iqm(&[1.0, 2.0, 3.0, 4.0, 100.0, -50.0, 5.0, 6.0]),
            Some(3.5)
        );
        assert_eq!(iqm(&[7.0]), Some(7.0));
        assert_eq!(iqm(&[1.0, 2.0, 3.0]), Some(2.0));
        assert_eq!(iqm(&[]), None);
    }

    #[test]
    fn the_stratified_bootstrap_interval_holds_the_estimate_and_keeps_strata_apart() {
        let a: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let b: Vec<f64> = (0..10).map(|i| 100.0 + i as f64).collect();
        let e = iqm_stratified(&[a.clone(), b.clone()]).unwrap();
        assert!(e.low <= e.value && e.value <= e.high, "{e:?}");
        // Resampling within strata keeps 10 low and 10 high values, so the IQM stays between
        // the strata; a pooled bootstrap could draw 15 high values and move it past 100.
        assert!(e.low > 4.0 && e.high < 105.0, "{e:?}");
        assert_eq!(
            iqm_stratified(&[a.clone(), b]),
            Some(e),
            "the same every time"
        );
        let constant = iqm_stratified(&[vec![3.0; 5]]).unwrap();
        assert_eq!(
            (constant.low, constant.value, constant.high),
            (3.0, 3.0, 3.0)
        );
    }
}
