//! Table 4: the ablation on Pendulum-v1.

use super::{
    INTERVAL_HEADER, interval_columns, markdown, paper_stats, records, reward, tick, variant_config,
};
use crate::experiments::aggregate::{delta_percent, format_delta, format_stats};
use crate::experiments::inference::{Difference, holm, paired};
use crate::experiments::{Results, paper};

pub(super) fn table4(results: &Results) -> String {
    let mut header = vec![
        "Variant",
        "head",
        "conformal",
        "adaptive",
        "c2",
        "Reward",
        "vs (1), paired by seed [95% CI]",
        "p",
        "p (Holm)",
        "paper Reward",
        "paper Delta vs (1) (%)",
    ];
    header.extend(INTERVAL_HEADER);
    header.push("seeds");
    let by_seed = |key: &str| -> Vec<(u64, f64)> {
        records(results, "Pendulum-v1", key)
            .iter()
            .map(|r| (r.config.seed, r.result.final_reward))
            .collect()
    };
    // Every variant runs on the same seeds: each against (1), paired by seed, and the p-values
    // adjusted for the comparisons made at once.
    let against_first: Vec<Option<Difference>> = match results.groups.first() {
        Some(first) => results
            .groups
            .iter()
            .enumerate()
            .map(|(i, g)| {
                (i > 0)
                    .then(|| paired(&by_seed(&first.variant.key), &by_seed(&g.variant.key)))
                    .flatten()
            })
            .collect(),
        None => Vec::new(),
    };
    let adjusted = holm(
        &against_first
            .iter()
            .map(|d| d.as_ref().map_or(f64::NAN, |d| d.p))
            .collect::<Vec<_>>(),
    );
    let paper_baseline = results
        .groups
        .first()
        .and_then(|g| paper::table4(&g.variant.key));
    let rows = results
        .groups
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let config = variant_config(g);
            let r = reward(&g.records);
            let p = paper::table4(&g.variant.key);
            let difference = against_first.get(i).and_then(Option::as_ref);
            let mut row = vec![
                g.variant.label.clone(),
                tick(config.as_ref().is_some_and(|c| c.uncertainty_head)),
                tick(config.as_ref().is_some_and(|c| c.conformal)),
                tick(config.as_ref().is_some_and(|c| c.adaptive_entropy)),
                config
                    .as_ref()
                    .map_or("-".into(), |c| format!("{}", c.ent_coef)),
                format_stats(r, 1),
                difference.map_or("-".into(), |d| {
                    format!("{:+.1} [{:+.1}, {:+.1}]", d.mean, d.low, d.high)
                }),
                difference.map_or("-".into(), |d| format!("{:.3}", d.p)),
                adjusted
                    .get(i)
                    .filter(|p| !p.is_nan())
                    .map_or("-".into(), |p| format!("{p:.3}")),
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
