//! The certified calibration of the final checkpoints.

use super::{markdown, reward};
use crate::agent::certify::CertifiedLevel;
use crate::experiments::Results;
use crate::experiments::aggregate::{format_stats, stats};
use crate::experiments::plan::CERTIFIED_ALPHAS;
use crate::experiments::records::{CertifiedRun, RunRecord};

/// Per environment, algorithm and alpha: the certified test coverage against its target, the
/// median width, and for CP-PPO the constant-width interval of the same checkpoints (paired by
/// seed); then the cost of a certification against the run's training.
pub(super) fn certified(results: &Results) -> String {
    let header = [
        "Environment",
        "algorithm",
        "target 1 - alpha",
        "test coverage",
        "lowest 95% CI bound",
        "runs with CI below target",
        "q-hat",
        "median width",
        "constant-width median width",
        "width ratio sigma / constant",
        "seeds",
    ];
    let mut rows = Vec::new();
    for group in &results.groups {
        let certified: Vec<&CertifiedRun> = group
            .records
            .iter()
            .filter_map(|r| r.certification.as_ref())
            .collect();
        for (i, &alpha) in CERTIFIED_ALPHAS.iter().enumerate() {
            let at = |run: &CertifiedRun| run.levels.get(i).cloned();
            let levels: Vec<CertifiedLevel> = certified.iter().filter_map(|r| at(r)).collect();
            let constant: Vec<CertifiedLevel> = certified
                .iter()
                .filter_map(|r| r.constant_width.as_ref()?.get(i).cloned())
                .collect();
            let lowest = levels
                .iter()
                .filter_map(|l| l.test_coverage_low)
                .fold(f64::INFINITY, f64::min);
            let below = levels
                .iter()
                .filter(|l| l.test_coverage_high.is_some_and(|h| h < 1.0 - alpha))
                .count();
            let ratios = levels
                .iter()
                .zip(&constant)
                .filter_map(|(l, c)| Some(l.median_width? / c.median_width?));
            rows.push(vec![
                group.env.clone(),
                group.variant.label.clone(),
                format!("{:.2}", 1.0 - alpha),
                format_stats(stats(levels.iter().filter_map(|l| l.test_coverage)), 3),
                if lowest.is_finite() {
                    format!("{lowest:.3}")
                } else {
                    "-".into()
                },
                below.to_string(),
                format_stats(stats(levels.iter().filter_map(|l| l.q_hat)), 3),
                format_stats(stats(levels.iter().filter_map(|l| l.median_width)), 2),
                format_stats(stats(constant.iter().filter_map(|l| l.median_width)), 2),
                format_stats(stats(ratios), 3),
                levels.len().to_string(),
            ]);
        }
    }
    let mut out = markdown(&header, &rows);
    let cost_header = [
        "Environment",
        "algorithm",
        "train wall (s)",
        "certification (s)",
        "certification / train",
        "env steps per certification",
        "final reward",
    ];
    let cost_rows: Vec<Vec<String>> = results
        .groups
        .iter()
        .map(|g| {
            let pairs: Vec<(&RunRecord, &CertifiedRun)> = g
                .records
                .iter()
                .filter_map(|r| Some((r, r.certification.as_ref()?)))
                .collect();
            vec![
                g.env.clone(),
                g.variant.label.clone(),
                format_stats(stats(pairs.iter().map(|(r, _)| r.result.wall_seconds)), 1),
                format_stats(stats(pairs.iter().map(|(_, c)| c.seconds)), 1),
                format_stats(
                    stats(pairs.iter().map(|(r, c)| c.seconds / r.result.wall_seconds)),
                    3,
                ),
                format_stats(stats(pairs.iter().map(|(_, c)| c.env_steps as f64)), 0),
                format_stats(reward(&g.records), 1),
            ]
        })
        .collect();
    out.push_str("\nCost of a certification (one thread, beside the run's own training):\n\n");
    out.push_str(&markdown(&cost_header, &cost_rows));
    out
}
