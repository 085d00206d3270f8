//! Table 3: PPO against CP-PPO per env, the controls (PPO with CP-PPO's entropy), and the
//! cross-check against Stable-Baselines3.

use super::{
    INTERVAL_HEADER, interval_columns, markdown, paper_stats, records, reward, variant_config,
};
use crate::agent::config::TrainConfig;
use crate::experiments::aggregate::{delta_percent, format_delta, format_stats, stats};
use crate::experiments::inference::{Difference, Estimate, holm, iqm_stratified, paired, welch};
use crate::experiments::{ExperimentError, Results, paper, reference};

pub(super) fn table3(results: &Results) -> Result<String, ExperimentError> {
    let mut header = vec![
        "Environment",
        "PPO",
        "CP-PPO",
        "paper PPO",
        "paper CP-PPO",
        "paper Delta (%)",
    ];
    header.extend(INTERVAL_HEADER);
    header.push("seeds");
    let mut rows = Vec::new();
    for env in results.experiment.envs() {
        let (ppo_paper, cp_paper) = paper::table3(env).unwrap_or_default();
        let paper_cols = [
            paper_stats(ppo_paper),
            paper_stats(cp_paper),
            format_delta(delta_percent(ppo_paper.0, cp_paper.0)),
        ];
        let mut row = vec![env.to_string()];
        let (ppo, cp) = (
            records(results, env, "ppo"),
            records(results, env, "cp-ppo"),
        );
        let (r_ppo, r_cp) = (reward(ppo), reward(cp));
        row.push(format_stats(r_ppo, 1));
        row.push(format_stats(r_cp, 1));
        row.extend(paper_cols);
        row.extend(interval_columns(cp));
        row.push(format!("{}/{}", ppo.len(), cp.len()));
        rows.push(row);
    }
    Ok(format!(
        "{}\n{}",
        markdown(&header, &rows),
        table3_controls(results)?
    ))
}

/// Table 3's variants, in column order: the paper's two and the matched-entropy control.
const TABLE3_VARIANTS: [&str; 3] = ["ppo", "ppo-matched-entropy", "cp-ppo"];

/// The comparisons tested by seed: (baseline, treatment, what it asks).
const TABLE3_PAIRS: [(&str, &str, &str); 2] = [
    ("ppo", "cp-ppo", "CP-PPO - PPO"),
    (
        "ppo-matched-entropy",
        "cp-ppo",
        "CP-PPO - matched-entropy PPO",
    ),
];

/// A group's runs by seed: the final reward, and the mean of the last 3 evaluations.
struct Outcomes {
    last: Vec<(u64, f64)>,
    last3: Vec<(u64, f64)>,
}

fn outcomes(results: &Results, env: &str, key: &str) -> Result<Outcomes, ExperimentError> {
    let Some(group) = results.group(env, key) else {
        return Ok(Outcomes {
            last: Vec::new(),
            last3: Vec::new(),
        });
    };
    let curves = results.curves(group)?;
    let last3 = group
        .records
        .iter()
        .zip(&curves)
        .filter_map(|(r, curve)| {
            let evals: Vec<f64> = curve
                .iter()
                .filter_map(|p| p.eval_reward_mean.map(f64::from))
                .collect();
            let tail = &evals[evals.len().saturating_sub(3)..];
            (!tail.is_empty())
                .then(|| (r.config.seed, tail.iter().sum::<f64>() / tail.len() as f64))
        })
        .collect();
    let last = group
        .records
        .iter()
        .map(|r| (r.config.seed, r.result.final_reward))
        .collect();
    Ok(Outcomes { last, last3 })
}

fn values(by_seed: &[(u64, f64)]) -> Vec<f64> {
    by_seed.iter().map(|(_, v)| *v).collect()
}

fn format_difference(d: Option<Difference>) -> Vec<String> {
    match d {
        None => vec!["-".into(); 3],
        Some(d) => vec![
            format!("{:+.1} [{:+.1}, {:+.1}]", d.mean, d.low, d.high),
            if d.t.is_finite() {
                format!("{:.2}", d.t)
            } else {
                "-".into()
            },
            if d.p.is_finite() {
                format!("{:.3}", d.p)
            } else {
                "-".into()
            },
        ],
    }
}

fn format_estimate(e: Option<Estimate>, decimals: usize) -> String {
    e.map_or("-".into(), |e| {
        format!(
            "{:.decimals$} [{:.decimals$}, {:.decimals$}]",
            e.value, e.low, e.high
        )
    })
}

/// The controls of Table 3, the comparisons paired by seed, the IQM with bootstrap intervals
/// and the cross-check against Stable-Baselines3's PPO.
fn table3_controls(results: &Results) -> Result<String, ExperimentError> {
    let envs = results.experiment.envs();
    let mut by_env = Vec::new();
    for env in envs {
        let mut row = Vec::new();
        for key in TABLE3_VARIANTS {
            row.push(outcomes(results, env, key)?);
        }
        by_env.push(row);
    }
    let column = |key: &str| {
        TABLE3_VARIANTS
            .iter()
            .position(|k| *k == key)
            .expect("TABLE3_PAIRS names Table 3's variants")
    };

    let mut header = vec!["Environment", "measure"];
    header.extend([
        "PPO",
        "PPO, c2 + mean beta",
        "CP-PPO",
        "c2 of the control",
        "seeds",
    ]);
    let mut reward_rows = Vec::new();
    for (env, row) in envs.iter().zip(&by_env) {
        for (measure, pick) in [
            (
                "last evaluation",
                (|o: &Outcomes| &o.last) as fn(&Outcomes) -> &Vec<(u64, f64)>,
            ),
            ("mean of last 3", |o: &Outcomes| &o.last3),
        ] {
            let mut cells = vec![env.to_string(), measure.to_string()];
            cells.extend(row.iter().map(|o| format_stats(stats(values(pick(o))), 1)));
            cells.push(
                variant_config_of(results, env, "ppo-matched-entropy")
                    .map_or("-".into(), |c| format!("{:.5}", c.ent_coef)),
            );
            cells.push(
                row.iter()
                    .map(|o| pick(o).len().to_string())
                    .collect::<Vec<_>>()
                    .join("/"),
            );
            reward_rows.push(cells);
        }
    }

    let mut paired_rows = Vec::new();
    let mut tests = Vec::new();
    for (env, row) in envs.iter().zip(&by_env) {
        for (base, treat, question) in TABLE3_PAIRS {
            for (measure, pick) in [
                (
                    "last evaluation",
                    (|o: &Outcomes| &o.last) as fn(&Outcomes) -> &Vec<(u64, f64)>,
                ),
                ("mean of last 3", |o: &Outcomes| &o.last3),
            ] {
                let (b, t) = (pick(&row[column(base)]), pick(&row[column(treat)]));
                let d = paired(b, t);
                let mut cells = vec![env.to_string(), question.to_string(), measure.to_string()];
                cells.extend(format_difference(d));
                cells.push(d.map_or("0".into(), |d| d.n.to_string()));
                paired_rows.push(cells);
                tests.push((measure, d.map_or(f64::NAN, |d| d.p)));
            }
        }
    }
    // The table's comparisons of one measure are one family: Holm over its envs and pairs.
    for measure in ["last evaluation", "mean of last 3"] {
        let rows: Vec<usize> = (0..tests.len())
            .filter(|&i| tests[i].0 == measure)
            .collect();
        let p: Vec<f64> = rows.iter().map(|&i| tests[i].1).collect();
        for (&i, adjusted) in rows.iter().zip(holm(&p)) {
            let cell = if adjusted.is_finite() {
                format!("{adjusted:.3}")
            } else {
                "-".into()
            };
            paired_rows[i].insert(6, cell);
        }
    }

    // IQM per env over seeds, then over all envs on scores normalised by the env's fixed
    // reference scores (random 0, solved 1: no env's reward scale dominates, and the scale
    // does not move with the runs compared), stratified by env.
    let mut iqm_rows = Vec::new();
    let mut normalised: Vec<Vec<Vec<f64>>> = vec![Vec::new(); TABLE3_VARIANTS.len()];
    for (env, row) in envs.iter().zip(&by_env) {
        let mut cells = vec![env.to_string()];
        cells.extend(
            row.iter()
                .map(|o| format_estimate(iqm_stratified(&[values(&o.last)]), 1)),
        );
        iqm_rows.push(cells);
        for (k, o) in row.iter().enumerate() {
            normalised[k].push(
                values(&o.last)
                    .iter()
                    .filter_map(|&v| reference::normalised(env, v))
                    .collect(),
            );
        }
    }
    let mut aggregate = vec!["all envs, normalised (random 0, solved 1)".to_string()];
    aggregate.extend(
        normalised
            .iter()
            .map(|strata| format_estimate(iqm_stratified(strata), 3)),
    );
    iqm_rows.push(aggregate);

    Ok(format!(
        "\n## Control: matched entropy\n\n\
         PPO with `ent_coef` = c2 + CP-PPO's mean beta (plan::MEAN_BETA, measured on the CP-PPO \
         runs of this table) weighs entropy as CP-PPO does on average: if CP-PPO's gain is an \
         entropy effect, this control has it too.\n\n{}\n\
         ## Paired by seed\n\nRuns of one seed share the env seeds and the initial actor and \
         critic, so differences are taken seed by seed: mean difference (absolute reward) with \
         its 95% t-interval, the paired t statistic, its two-sided p, and p adjusted by Holm's \
         method over the table's comparisons of the same measure (five envs, two comparisons). \
         Relative differences (Delta %) are left out: rewards have an arbitrary zero. \
         \"CP-PPO - matched-entropy PPO\" asks whether CP-PPO is more than an entropy \
         schedule.\n\n{}\n## Interquartile mean (IQM)\n\nIQM of the final reward over seeds \
         with 95% \
         percentile-bootstrap intervals (50,000 resamples, as rliable; across envs, stratified by env), as \
         Agarwal et al. (2021) recommend for few seeds. Across envs the scores are normalised by \
         fixed reference scores (experiments::reference: a uniformly random policy's mean return \
         is 0, Gymnasium's reward threshold 1; Pendulum, which has none, takes -150).\n\n{}\n{}",
        markdown(&header, &reward_rows),
        markdown(
            &[
                "Environment",
                "comparison",
                "measure",
                "difference [95% CI]",
                "t",
                "p",
                "p (Holm)",
                "pairs",
            ],
            &paired_rows
        ),
        markdown(
            &["Environment", "PPO", "PPO, c2 + mean beta", "CP-PPO",],
            &iqm_rows
        ),
        sb3_cross_check(results, envs, &by_env, column("ppo"))?,
    ))
}

/// One run of Stable-Baselines3's PPO on a Table 2 preset (`benches/sb3_learning.sh`).
#[derive(serde::Deserialize)]
struct Sb3Run {
    env: String,
    final_reward: f64,
    final_reward_last3: f64,
}

/// SB3's PPO beside ours on the envs it was run on: the claim "SB3 semantics" on outcomes.
fn sb3_cross_check(
    results: &Results,
    envs: &[&str],
    by_env: &[Vec<Outcomes>],
    ppo: usize,
) -> Result<String, ExperimentError> {
    let path = results.dir.join("../sb3/runs.jsonl");
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok(
                "\n## SB3 cross-check\n\nNot run: `benches/sb3_learning.sh` writes \
                       `results/sb3/runs.jsonl`.\n"
                    .into(),
            );
        }
        Err(source) => return Err(ExperimentError::Io { path, source }),
    };
    let runs: Vec<Sb3Run> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(serde_json::from_str)
        .collect::<Result<_, _>>()
        .map_err(|e| ExperimentError::Io {
            path: path.clone(),
            source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
        })?;
    let mut rows = Vec::new();
    for (env, row) in envs.iter().zip(by_env) {
        let sb3: Vec<&Sb3Run> = runs.iter().filter(|r| r.env == *env).collect();
        if sb3.is_empty() {
            continue;
        }
        let ours = &row[ppo];
        for (measure, theirs, mine) in [
            (
                "last evaluation",
                sb3.iter().map(|r| r.final_reward).collect::<Vec<_>>(),
                values(&ours.last),
            ),
            (
                "mean of last 3",
                sb3.iter().map(|r| r.final_reward_last3).collect(),
                values(&ours.last3),
            ),
        ] {
            let d = welch(&theirs, &mine);
            rows.push(vec![
                env.to_string(),
                measure.to_string(),
                format_stats(stats(theirs.iter().copied()), 1),
                format_stats(stats(mine.iter().copied()), 1),
                d.map_or("-".into(), |d| {
                    format!("{:+.1} [{:+.1}, {:+.1}]", d.mean, d.low, d.high)
                }),
                d.map_or("-".into(), |d| format!("{:.3}", d.p)),
                format!("{}/{}", theirs.len(), mine.len()),
            ]);
        }
    }
    Ok(format!(
        "\n## SB3 cross-check\n\nStable-Baselines3's PPO on the same Table 2 presets and \
         evaluation protocol (`benches/sb3_learning.sh`; results/sb3/summary.md has its \
         versions), beside our PPO. Seeds do not pair across implementations: Welch's test.\n\n{}",
        markdown(
            &[
                "Environment",
                "measure",
                "SB3 PPO",
                "our PPO",
                "ours - SB3 [95% CI]",
                "p",
                "seeds (SB3/ours)",
            ],
            &rows
        )
    ))
}

/// The resolved config of one of the experiment's variants on `env`.
fn variant_config_of(results: &Results, env: &str, key: &str) -> Option<TrainConfig> {
    results.group(env, key).and_then(variant_config)
}
