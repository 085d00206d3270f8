//! Table 5 / Figures 5 and 6: one parameter swept (alpha, N_cal) on Pendulum-v1.

use super::{INTERVAL_HEADER, interval_columns, markdown, reward};
use crate::experiments::aggregate::format_stats;
use crate::experiments::records::RunRecord;
use crate::experiments::{Results, paper};

/// One row per value of the swept parameter (alpha or N_cal), coverage first: the question of
/// Table 5 and Figures 5-6 is whether coverage sits at 1 - alpha.
pub(super) fn sweep(
    results: &Results,
    parameter: &str,
    value: impl Fn(&RunRecord) -> String,
) -> String {
    let mut header = vec![parameter, "target 1 - alpha"];
    header.extend(INTERVAL_HEADER);
    header.extend(["paper coverage", "Reward", "seeds"]);
    let rows = results
        .groups
        .iter()
        .filter_map(|g| {
            let first = g.records.first()?;
            let alpha = first.config.alpha;
            let mut row = vec![value(first), format!("{:.2}", 1.0 - alpha)];
            row.extend(interval_columns(&g.records));
            row.push(format!("{:.3}", paper::reported_coverage(alpha)));
            row.push(format_stats(reward(&g.records), 1));
            row.push(g.records.len().to_string());
            Some(row)
        })
        .collect::<Vec<_>>();
    markdown(&header, &rows)
}
