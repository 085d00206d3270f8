//! The certified calibration of the final checkpoints.

use super::{markdown, reward};
use crate::agent::certify::CertifiedLevel;
use crate::experiments::aggregate::{format_stats, stats};
use crate::experiments::plan::CERTIFIED_ALPHAS;
use crate::experiments::records::{CertifiedRun, RunRecord};
use crate::experiments::{Group, Results};

/// Where a run's record keeps one policy's certification.
type CertificationOf = fn(&RunRecord) -> Option<&CertifiedRun>;

/// The policies a run may be certified for, and where its record keeps each certification.
const POLICIES: [(&str, CertificationOf); 2] = [
    ("sampled", |r| r.certification.as_ref()),
    ("greedy", |r| r.certification_greedy.as_ref()),
];

/// Per environment, algorithm, certified policy and alpha: the certified test coverage against
/// its target, the median width, and for CP-PPO the constant-width interval of the same
/// checkpoints (paired by seed); then the cost of the certifications against the run's
/// training.
pub(super) fn certified(results: &Results) -> String {
    let header = [
        "Environment",
        "algorithm",
        "policy",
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
        for (policy, certification) in POLICIES {
            let certified: Vec<&CertifiedRun> =
                group.records.iter().filter_map(certification).collect();
            if !certified.is_empty() {
                rows.extend(policy_rows(group, policy, &certified));
            }
        }
    }
    let mut out = markdown(&header, &rows);
    let cost_header = [
        "Environment",
        "algorithm",
        "policies",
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
            // Every certification of a run, both policies' when it has both.
            let runs: Vec<(&RunRecord, Vec<&CertifiedRun>)> = g
                .records
                .iter()
                .map(|r| {
                    (
                        r,
                        POLICIES
                            .iter()
                            .filter_map(|(_, c)| c(r))
                            .collect::<Vec<_>>(),
                    )
                })
                .filter(|(_, c)| !c.is_empty())
                .collect();
            let total = |c: &[&CertifiedRun], f: fn(&CertifiedRun) -> f64| -> f64 {
                c.iter().map(|&c| f(c)).sum()
            };
            let policies: Vec<&str> = POLICIES
                .iter()
                .filter(|(_, c)| g.records.iter().any(|r| c(r).is_some()))
                .map(|(name, _)| *name)
                .collect();
            vec![
                g.env.clone(),
                g.variant.label.clone(),
                policies.join(" + "),
                format_stats(stats(runs.iter().map(|(r, _)| r.result.wall_seconds)), 1),
                format_stats(stats(runs.iter().map(|(_, c)| total(c, |c| c.seconds))), 1),
                format_stats(
                    stats(
                        runs.iter()
                            .map(|(r, c)| total(c, |c| c.seconds) / r.result.wall_seconds),
                    ),
                    3,
                ),
                format_stats(
                    stats(runs.iter().map(|(_, c)| total(c, |c| c.env_steps as f64))),
                    0,
                ),
                format_stats(reward(&g.records), 1),
            ]
        })
        .collect();
    out.push_str(
        "\nCost of a run's certifications, both policies' where it takes both (one thread, \
         beside the run's own training):\n\n",
    );
    out.push_str(&markdown(&cost_header, &cost_rows));
    out
}

/// The table's rows of one group's certifications of one policy: one per alpha.
fn policy_rows(group: &Group, policy: &str, certified: &[&CertifiedRun]) -> Vec<Vec<String>> {
    CERTIFIED_ALPHAS
        .iter()
        .enumerate()
        .map(|(i, &alpha)| {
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
            vec![
                group.env.clone(),
                group.variant.label.clone(),
                policy.to_string(),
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
            ]
        })
        .collect()
}
