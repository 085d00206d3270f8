//! Table 4: the ablation on Pendulum-v1.

use super::{
    INTERVAL_HEADER, interval_columns, markdown, paper_stats, records, reward, tick, variant_config,
};
use crate::experiments::aggregate::{delta_percent, format_delta, format_stats};
use crate::experiments::inference::paired;
use crate::experiments::{Results, paper};

pub(super) fn table4(results: &Results) -> String {
    let mut header = vec![
        "Variant",
        "head",
        "conformal",
        "adaptive",
        "c2",
        "Reward",
        "Delta vs (1) (%)",
        "paper Reward",
        "paper Delta vs (1) (%)",
    ];
    header.extend(INTERVAL_HEADER);
    header.push("seeds");
    let baseline = results.groups.first().and_then(|g| reward(&g.records));
    let paper_baseline = results
        .groups
        .first()
        .and_then(|g| paper::table4(&g.variant.key));
    let rows = results
        .groups
        .iter()
        .map(|g| {
            let config = variant_config(g);
            let r = reward(&g.records);
            let p = paper::table4(&g.variant.key);
            let mut row = vec![
                g.variant.label.clone(),
                tick(config.as_ref().is_some_and(|c| c.uncertainty_head)),
                tick(config.as_ref().is_some_and(|c| c.conformal)),
                tick(config.as_ref().is_some_and(|c| c.adaptive_entropy)),
                config
                    .as_ref()
                    .map_or("-".into(), |c| format!("{}", c.ent_coef)),
                format_stats(r, 1),
                format_delta(
                    baseline
                        .zip(r)
                        .and_then(|(b, r)| delta_percent(b.mean, r.mean)),
                ),
                p.map_or("-".into(), paper_stats),
                format_delta(
                    paper_baseline
                        .zip(p)
                        .and_then(|(b, p)| delta_percent(b.0, p.0)),
                ),
            ];
            row.extend(interval_columns(&g.records));
            row.push(g.records.len().to_string());
            row
        })
        .collect::<Vec<_>>();
    let by_seed = |key: &str| -> Vec<(u64, f64)> {
        records(results, "Pendulum-v1", key)
            .iter()
            .map(|r| (r.config.seed, r.result.final_reward))
            .collect()
    };
    let detached = paired(&by_seed("v5-full"), &by_seed("v6-detached")).map_or(
        "not enough paired seeds".to_string(),
        |d| {
            format!(
                "{:+.1} [{:+.1}, {:+.1}], t = {:.2}, p = {:.3} over {} seeds",
                d.mean, d.low, d.high, d.t, d.p, d.n
            )
        },
    );
    format!(
        "{}\n(6) - (5), paired by seed: {detached}. (6) keeps L_UNC's gradient out of the \
         critic's trunk: the head learns on the critic's features without shaping them.\n",
        markdown(&header, &rows)
    )
}
