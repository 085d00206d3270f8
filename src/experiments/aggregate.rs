//! Across-seed statistics: mean, standard deviation, the paper's Delta %, and curves aligned by
//! step.

use std::collections::BTreeMap;

/// Mean and spread of one quantity over runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (n - 1 in the denominator); None for a single value, whose
    /// spread is unknown rather than zero.
    pub std: Option<f64>,
}

/// The statistics of the finite values; None when there is none.
pub fn stats(values: impl IntoIterator<Item = f64>) -> Option<Stats> {
    let values: Vec<f64> = values.into_iter().filter(|v| v.is_finite()).collect();
    let n = values.len();
    if n == 0 {
        return None;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let std = (n > 1).then(|| {
        let ss: f64 = values.iter().map(|v| (v - mean).powi(2)).sum();
        (ss / (n - 1) as f64).sqrt()
    });
    Some(Stats { n, mean, std })
}

/// The paper's Delta (%) of Table 3: 100 * (treatment - baseline) / |baseline|, so that an
/// improvement is positive whatever the sign of the rewards (Pendulum: -474.5 -> -176.1 is
/// +62.9). None when the baseline is 0.
pub fn delta_percent(baseline: f64, treatment: f64) -> Option<f64> {
    (baseline != 0.0 && baseline.is_finite() && treatment.is_finite())
        .then(|| 100.0 * (treatment - baseline) / baseline.abs())
}

/// `mean ± std` with `decimals` digits; the mean alone for a single run; `-` for no data.
pub fn format_stats(s: Option<Stats>, decimals: usize) -> String {
    match s {
        None => "-".to_string(),
        Some(Stats {
            mean, std: None, ..
        }) => format!("{mean:.decimals$}"),
        Some(Stats {
            mean,
            std: Some(std),
            ..
        }) => format!("{mean:.decimals$} ± {std:.decimals$}"),
    }
}

/// A signed percentage, `-` when undefined.
pub fn format_delta(d: Option<f64>) -> String {
    d.map_or("-".to_string(), |d| format!("{d:+.1}"))
}

/// Aligns runs' curves by step: for every step at which at least one run has a value, the
/// statistics over the runs that have one there. Runs of one configuration share their
/// evaluation and update schedule, so their steps coincide.
pub fn band<'a, P: 'a>(
    curves: impl IntoIterator<Item = &'a [P]>,
    step: impl Fn(&P) -> u64,
    value: impl Fn(&P) -> Option<f64>,
) -> Vec<(u64, Stats)> {
    let mut by_step: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
    for curve in curves {
        for p in curve {
            if let Some(v) = value(p) {
                by_step.entry(step(p)).or_default().push(v);
            }
        }
    }
    by_step
        .into_iter()
        .filter_map(|(s, values)| stats(values).map(|st| (s, st)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_are_the_mean_and_the_sample_std() {
        let s = stats([2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]).unwrap();
        assert_eq!((s.n, s.mean), (8, 5.0));
        // Sum of squares 32 over n - 1 = 7.
        assert!((s.std.unwrap() - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        let one = stats([3.5]).unwrap();
        assert_eq!((one.mean, one.std), (3.5, None));
        assert_eq!(stats([]), None);
        assert_eq!(
            stats([f64::NAN, 1.0]).unwrap().n,
            1,
            "non-finite values are skipped"
        );
    }

    #[test]
    fn delta_reproduces_the_papers_table_3() {
        let d = |b, t| (delta_percent(b, t).unwrap() * 10.0).round() / 10.0;
        assert_eq!(d(-474.5, -176.1), 62.9);
        assert_eq!(d(500.0, 493.7), -1.3);
        assert_eq!(d(-125.1, -123.9), 1.0);
        assert_eq!(d(113.7, 125.0), 9.9);
        assert_eq!(d(171.0, 170.6), -0.2);
        assert_eq!(delta_percent(0.0, 1.0), None);
    }

    #[test]
    fn formatting_shows_what_is_known() {
        assert_eq!(format_stats(stats([1.0, 3.0]), 1), "2.0 ± 1.4");
        assert_eq!(format_stats(stats([1.0]), 2), "1.00");
        assert_eq!(format_stats(None, 1), "-");
        assert_eq!(format_delta(Some(62.94)), "+62.9");
        assert_eq!(format_delta(None), "-");
    }

    #[test]
    fn bands_align_runs_by_step() {
        let a = [(10u64, Some(1.0)), (20, Some(3.0)), (30, None)];
        let b = [(10u64, Some(3.0)), (20, Some(5.0)), (30, Some(7.0))];
        let bands = band([&a[..], &b[..]], |p| p.0, |p| p.1);
        let means: Vec<_> = bands.iter().map(|(s, st)| (*s, st.mean, st.n)).collect();
        assert_eq!(means, vec![(10, 2.0, 2), (20, 4.0, 2), (30, 7.0, 1)]);
    }
}
