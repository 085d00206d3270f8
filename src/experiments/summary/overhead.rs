//! Section 5.7: the wall-clock overhead of CP-PPO over PPO.

use super::{markdown, over, records};
use crate::experiments::aggregate::{format_stats, stats};
use crate::experiments::records::RunRecord;
use crate::experiments::{Results, paper};

/// Per environment, PPO and CP-PPO runs paired by seed (they ran one after the other): the
/// ratio of wall time (evaluation included) and of training throughput (evaluation excluded).
pub(super) fn overhead(results: &Results) -> String {
    let header = [
        "Environment",
        "pairs",
        "PPO wall (s)",
        "CP-PPO wall (s)",
        "wall ratio CP/PPO",
        "PPO train steps/s",
        "CP-PPO train steps/s",
        "train-time ratio CP/PPO",
        "paper ratio",
    ];
    let mut rows = Vec::new();
    for env in results.experiment.envs() {
        let (ppo, cp) = (
            records(results, env, "ppo"),
            records(results, env, "cp-ppo"),
        );
        let pairs: Vec<(&RunRecord, &RunRecord)> = ppo
            .iter()
            .filter_map(|p| {
                cp.iter()
                    .find(|c| c.result.seed == p.result.seed)
                    .map(|c| (p, c))
            })
            .collect();
        let ratio = |f: fn(&RunRecord) -> f64| stats(pairs.iter().map(|(p, c)| f(c) / f(p)));
        rows.push(vec![
            env.to_string(),
            pairs.len().to_string(),
            format_stats(over(ppo, |r| Some(r.result.wall_seconds)), 1),
            format_stats(over(cp, |r| Some(r.result.wall_seconds)), 1),
            format_stats(ratio(|r| r.result.wall_seconds), 3),
            format_stats(over(ppo, |r| Some(r.result.steps_per_second)), 0),
            format_stats(over(cp, |r| Some(r.result.steps_per_second)), 0),
            // Time per step is 1 / throughput.
            format_stats(ratio(|r| 1.0 / r.result.steps_per_second), 3),
            format!("~{}", paper::OVERHEAD_RATIO),
        ]);
    }
    markdown(&header, &rows)
}
