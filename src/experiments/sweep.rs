//! Sweeps: one job body, parameters to vary over it, and seeds that every configuration runs on
//! (`POST /sweeps`, and the paper's tables as specs). This module expands a spec into its jobs
//! and computes what a sweep reports: each configuration's aggregate over seeds with its
//! uncertainty, and two configurations compared seed by seed.

use std::collections::BTreeMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;

use super::inference::{self, Estimate};
use crate::agent::config::{ConfigOverrides, field_ranges};

/// Most jobs one sweep may hold (configurations x seeds).
pub const MAX_SWEEP_JOBS: usize = 1000;

/// A sweep as it is posted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// A name for people; not unique.
    #[schema(min_length = 1, max_length = 200)]
    pub name: String,
    /// A job body (`POST /jobs`): what every configuration shares. It may not set `seed`.
    #[serde(serialize_with = "given_fields")]
    pub base: ConfigOverrides,
    /// Named sets of fields, each a configuration of its own (an ablation's variants, which
    /// no grid of single fields gives); the grid of `parameters` is taken within each.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub variants: Vec<SweepVariant>,
    /// The fields to vary, each by a list of values or a range, by name of the job body's
    /// fields (`algorithm`, `learning_rate`, `n_cal`...).
    #[serde(default)]
    pub parameters: BTreeMap<String, Parameter>,
    #[serde(default)]
    pub method: Method,
    /// How many configurations a random sweep draws (random only).
    #[schema(minimum = 1)]
    pub configs: Option<usize>,
    /// The seeds every configuration runs on, so that configurations pair by seed.
    #[schema(min_items = 1)]
    pub seeds: Vec<u64>,
    /// Most of the sweep's jobs training at once; all of them when left out.
    #[schema(minimum = 1)]
    pub max_concurrency: Option<usize>,
    /// Seeds a random sweep's draws (random only).
    #[serde(default)]
    pub sampler_seed: u64,
    /// Successive halving of the configurations on the aggregate over seeds; off when left
    /// out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub early_stopping: Option<EarlyStopping>,
}

/// Successive halving: at each rung, once every configuration still running has every seed's
/// run at that point of its training (or ended), the configurations are ranked by the mean over
/// seeds of their evaluation reward there, and only the best `keep` of them go on; the others'
/// jobs are cancelled. A run's reward at a rung is its first evaluation at or after the rung's
/// step, so the decision depends on the runs alone, never on which job ran first: the same
/// sweep stops the same configurations on any number of workers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EarlyStopping {
    /// Where the configurations are compared, as fractions of each job's `total_steps`:
    /// increasing, each in (0, 1).
    #[schema(min_items = 1)]
    pub rungs: Vec<f64>,
    /// The fraction of the configurations still running that each rung keeps, rounded up (at
    /// least one); 0.5 halves them.
    #[serde(default = "half")]
    #[schema(exclusive_minimum = 0.0, exclusive_maximum = 1.0)]
    pub keep: f64,
}

fn half() -> f64 {
    0.5
}

impl EarlyStopping {
    fn validate(&self, configs: usize) -> Result<(), SpecError> {
        let fail = |message: &str| Err(SpecError(format!("early_stopping: {message}")));
        if self.rungs.is_empty() || self.rungs.len() > MAX_RUNGS {
            return fail(&format!("rungs must hold 1 to {MAX_RUNGS} fractions"));
        }
        if !self.rungs.iter().all(|&f| f > 0.0 && f < 1.0) {
            return fail("each rung must be a fraction of total_steps in (0, 1)");
        }
        if !self.rungs.windows(2).all(|w| w[0] < w[1]) {
            return fail("rungs must increase");
        }
        if !(self.keep > 0.0 && self.keep < 1.0) {
            return fail("keep must be in (0, 1)");
        }
        if configs < 2 {
            return fail("a sweep of one configuration has nothing to compare");
        }
        Ok(())
    }
}

/// Most rungs a sweep's early stopping may have.
const MAX_RUNGS: usize = 10;

/// The configurations a rung keeps: of `scores` (a configuration and its mean evaluation
/// reward over seeds at the rung; None when no seed reached it, which ranks last), the best
/// ceil(keep x n), at least one; of equal scores the lower index first. In index order.
pub fn kept_at_rung(keep: f64, scores: &[(usize, Option<f64>)]) -> Vec<usize> {
    let kept = ((keep * scores.len() as f64).ceil() as usize).clamp(1, scores.len().max(1));
    let mut ranked = scores.to_vec();
    ranked.sort_by(|(a, x), (b, y)| {
        let score = |s: &Option<f64>| s.filter(|v| !v.is_nan()).unwrap_or(f64::NEG_INFINITY);
        score(y).total_cmp(&score(x)).then(a.cmp(b))
    });
    let mut kept: Vec<usize> = ranked.into_iter().take(kept).map(|(c, _)| c).collect();
    kept.sort_unstable();
    kept
}

/// A job body as it was given: the fields it sets, without the ones it leaves to the preset.
fn given_fields<S: serde::Serializer>(body: &ConfigOverrides, to: S) -> Result<S::Ok, S::Error> {
    let mut fields = serde_json::to_value(body).map_err(serde::ser::Error::custom)?;
    if let Value::Object(fields) = &mut fields {
        fields.retain(|_, value| !value.is_null());
    }
    fields.serialize(to)
}

/// A named configuration: fields of a job body over the sweep's base.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SweepVariant {
    /// Unique in its sweep; a configuration's `parameters` name it as `variant`.
    #[schema(min_length = 1, max_length = 100)]
    pub name: String,
    /// What tables and plots print (the name when left out).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// Fields of a job body (`POST /jobs`), over the base.
    #[schema(value_type = Object)]
    pub fields: serde_json::Map<String, Value>,
}

/// How a parameter varies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(untagged, deny_unknown_fields)]
pub enum Parameter {
    /// These values (a grid takes each; a random sweep draws one uniformly).
    Values { values: Vec<Value> },
    /// A number in [min, max], drawn uniformly on the scale (random sweeps only); a count
    /// field's draw is rounded to the nearest integer.
    Range {
        min: f64,
        max: f64,
        #[serde(default)]
        scale: Scale,
    },
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    #[default]
    Linear,
    Log,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Every combination of the parameters' values.
    #[default]
    Grid,
    /// `configs` draws of the parameters, from `sampler_seed`.
    Random,
}

/// What is wrong with a spec: the API's 422.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SpecError(pub String);

/// One configuration of a sweep: its parameters' values and the job body of each seed.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedConfig {
    /// Its variant's name (as `variant`, first) and its grid point's values.
    pub parameters: serde_json::Map<String, Value>,
    pub variant: Option<SweepVariant>,
    /// (seed, job body), in the order of the spec's seeds.
    pub jobs: Vec<(u64, ConfigOverrides)>,
}

impl SweepSpec {
    /// The configurations, in order (a grid's last parameter varies fastest), each with a job
    /// body per seed. Whether a body is a valid job (its ranges, the server's limits) is the
    /// caller's check, as for `POST /jobs`.
    pub fn expand(&self) -> Result<Vec<PlannedConfig>, SpecError> {
        let fail = |message: String| Err(SpecError(message));
        if self.name.trim().is_empty() || self.name.len() > 200 {
            return fail("name must be 1 to 200 characters".into());
        }
        if self.seeds.is_empty() {
            return fail("seeds must hold at least one seed".into());
        }
        let mut seeds = self.seeds.clone();
        seeds.sort_unstable();
        if let Some(pair) = seeds.windows(2).find(|w| w[0] == w[1]) {
            return fail(format!("seeds holds {} twice", pair[0]));
        }
        if self.base.seed.is_some() || self.parameters.contains_key("seed") {
            return fail("seed is set by seeds, not by base or parameters".into());
        }
        if self.max_concurrency == Some(0) {
            return fail("max_concurrency must be at least 1".into());
        }
        let base = match serde_json::to_value(&self.base) {
            Ok(Value::Object(base)) => base,
            _ => return fail("base must be a job body".into()),
        };
        for (i, variant) in self.variants.iter().enumerate() {
            let name = &variant.name;
            if name.trim().is_empty() || name.len() > 100 {
                return fail(format!("variants[{i}]: name must be 1 to 100 characters"));
            }
            if self.variants[..i].iter().any(|v| v.name == *name) {
                return fail(format!("variants: {name} is named twice"));
            }
            if variant.fields.contains_key("seed") {
                return fail(format!("variants: {name}: seed is set by seeds"));
            }
            let mut probe = base.clone();
            probe.extend(variant.fields.clone());
            serde_json::from_value::<ConfigOverrides>(Value::Object(probe))
                .map_err(|e| SpecError(format!("variants: {name}: {e}")))?;
        }
        if self.parameters.contains_key("variant") {
            return fail("variant is the name of a variant, not a parameter".into());
        }
        for (field, parameter) in &self.parameters {
            // A field the job body does not have is the first thing a typo gives.
            let mut probe = base.clone();
            probe.insert(field.clone(), Value::Null);
            serde_json::from_value::<ConfigOverrides>(Value::Object(probe))
                .map_err(|_| SpecError(format!("parameters: {field} is not a field of a job")))?;
            match parameter {
                Parameter::Values { values } if values.is_empty() => {
                    return fail(format!(
                        "parameters: {field} has no values: the grid is empty"
                    ));
                }
                Parameter::Range { min, max, scale } => {
                    if !(min.is_finite() && max.is_finite() && min <= max) {
                        return fail(format!("parameters: {field} needs finite min <= max"));
                    }
                    if *scale == Scale::Log && *min <= 0.0 {
                        return fail(format!("parameters: {field} on a log scale needs min > 0"));
                    }
                    if !field_ranges().iter().any(|r| r.field == field) {
                        return fail(format!(
                            "parameters: {field} is not numeric: give it values, not a range"
                        ));
                    }
                    if self.method == Method::Grid {
                        return fail(format!(
                            "parameters: a grid takes values; {field} is a range (method random draws from it)"
                        ));
                    }
                }
                Parameter::Values { .. } => {}
            }
        }
        let points = match (self.method, self.configs) {
            (Method::Grid, Some(_)) => {
                return fail("configs is for method random; a grid has every combination".into());
            }
            (Method::Grid, None) => self.grid(),
            (Method::Random, None | Some(0)) => {
                return fail("method random needs configs >= 1".into());
            }
            (Method::Random, Some(n)) if n > MAX_SWEEP_JOBS => {
                return fail(format!("configs must be at most {MAX_SWEEP_JOBS}"));
            }
            (Method::Random, Some(n)) => self.draws(n),
        };
        let variants: Vec<Option<&SweepVariant>> = if self.variants.is_empty() {
            vec![None]
        } else {
            self.variants.iter().map(Some).collect()
        };
        let configs = variants.len().saturating_mul(points.len());
        let jobs = configs.saturating_mul(self.seeds.len());
        if jobs > MAX_SWEEP_JOBS {
            return fail(format!(
                "{configs} configurations x {} seeds are {jobs} jobs; a sweep holds at most {MAX_SWEEP_JOBS}",
                self.seeds.len()
            ));
        }
        if let Some(early_stopping) = &self.early_stopping {
            early_stopping.validate(configs)?;
        }
        let configs = variants.into_iter().flat_map(|variant| {
            points.iter().map(move |point| {
                let mut parameters = serde_json::Map::new();
                if let Some(variant) = variant {
                    parameters.insert("variant".into(), variant.name.clone().into());
                }
                parameters.extend(point.clone());
                (variant, point.clone(), parameters)
            })
        });
        configs
            .map(|(variant, point, parameters)| {
                let jobs = self
                    .seeds
                    .iter()
                    .map(|&seed| {
                        let mut body = base.clone();
                        if let Some(variant) = variant {
                            body.extend(variant.fields.clone());
                        }
                        body.extend(point.clone());
                        body.insert("seed".into(), seed.into());
                        let body = serde_json::from_value(Value::Object(body)).map_err(|e| {
                            SpecError(format!("the configuration {parameters:?}: {e}"))
                        })?;
                        Ok((seed, body))
                    })
                    .collect::<Result<_, SpecError>>()?;
                Ok(PlannedConfig {
                    parameters,
                    variant: variant.cloned(),
                    jobs,
                })
            })
            .collect()
    }

    /// Every combination of the values, the last parameter fastest.
    fn grid(&self) -> Vec<serde_json::Map<String, Value>> {
        let mut points = vec![serde_json::Map::new()];
        for (field, parameter) in &self.parameters {
            let Parameter::Values { values } = parameter else {
                unreachable!("a grid's ranges were refused");
            };
            points = points
                .into_iter()
                .flat_map(|point| {
                    values.iter().map(move |value| {
                        let mut point = point.clone();
                        point.insert(field.clone(), value.clone());
                        point
                    })
                })
                .collect();
        }
        points
    }

    /// `n` draws of every parameter, in the order of their names, from `sampler_seed`.
    fn draws(&self, n: usize) -> Vec<serde_json::Map<String, Value>> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.sampler_seed);
        let counts: Vec<&str> = field_ranges()
            .iter()
            .filter(|r| r.integer)
            .map(|r| r.field)
            .collect();
        (0..n)
            .map(|_| {
                self.parameters
                    .iter()
                    .map(|(field, parameter)| {
                        let value = match parameter {
                            Parameter::Values { values } => {
                                values[rng.random_range(0..values.len())].clone()
                            }
                            Parameter::Range { min, max, scale } => {
                                let u: f64 = rng.random();
                                let x = match scale {
                                    Scale::Linear => min + u * (max - min),
                                    Scale::Log => (min.ln() + u * (max.ln() - min.ln())).exp(),
                                };
                                if counts.contains(&field.as_str()) {
                                    Value::from(x.round() as u64)
                                } else {
                                    Value::from(x)
                                }
                            }
                        };
                        (field.clone(), value)
                    })
                    .collect()
            })
            .collect()
    }
}

/// One run of a sweep, as its statistics see it.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutcome {
    pub seed: u64,
    /// The last evaluation's mean return.
    pub final_reward: f64,
    /// The mean of the last three evaluations' mean returns.
    pub last3: f64,
    pub coverage_online: Option<f64>,
    /// The certification's coverage on its held-out test episodes.
    pub coverage_certified: Option<f64>,
    /// The certification's median interval width (2 q sigma(s)) on its test states.
    pub interval_width: Option<f64>,
}

/// Which number of a run a comparison is about.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// The last evaluation's mean return (the paper's final reward).
    #[default]
    FinalReward,
    /// The mean of the last three evaluations.
    Last3,
}

impl Metric {
    fn of(self, run: &RunOutcome) -> f64 {
        match self {
            Metric::FinalReward => run.final_reward,
            Metric::Last3 => run.last3,
        }
    }
}

/// A value with its 95% interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Interval {
    pub value: f64,
    pub low: f64,
    pub high: f64,
}

impl From<Estimate> for Interval {
    fn from(e: Estimate) -> Interval {
        Interval {
            value: e.value,
            low: e.low,
            high: e.high,
        }
    }
}

/// A configuration's finished runs over seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ConfigSummary {
    /// Runs that finished (succeeded).
    pub n: usize,
    /// Of the final reward, over seeds.
    pub mean: Option<f64>,
    /// Sample standard deviation (None below two runs).
    pub std: Option<f64>,
    pub median: Option<f64>,
    /// Interquartile mean with its 95% percentile-bootstrap interval (rliable's).
    pub iqm: Option<Interval>,
    /// The mean over seeds of each run's last three evaluations.
    pub last3_mean: Option<f64>,
    /// Means over seeds.
    pub coverage_online: Option<f64>,
    pub coverage_certified: Option<f64>,
    pub interval_width: Option<f64>,
}

/// The aggregate of a configuration's runs.
pub fn summarize(runs: &[RunOutcome]) -> ConfigSummary {
    let finals: Vec<f64> = runs.iter().map(|r| r.final_reward).collect();
    let stats = super::aggregate::stats(finals.iter().copied());
    let mean_of = |f: fn(&RunOutcome) -> Option<f64>| {
        super::aggregate::stats(runs.iter().filter_map(f)).map(|s| s.mean)
    };
    ConfigSummary {
        n: runs.len(),
        mean: stats.map(|s| s.mean),
        std: stats.and_then(|s| s.std),
        median: median(&finals),
        iqm: inference::iqm_stratified(std::slice::from_ref(&finals)).map(Interval::from),
        last3_mean: mean_of(|r| Some(r.last3)),
        coverage_online: mean_of(|r| r.coverage_online),
        coverage_certified: mean_of(|r| r.coverage_certified),
        interval_width: mean_of(|r| r.interval_width),
    }
}

fn median(values: &[f64]) -> Option<f64> {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(sorted[n / 2]),
        _ => Some((sorted[n / 2 - 1] + sorted[n / 2]) / 2.0),
    }
}

/// Configuration `b` against configuration `a`, on the seeds both finished.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Comparison {
    pub metric: Metric,
    /// Seeds both configurations finished.
    pub pairs: usize,
    /// mean(b - a) over the pairs, with its 95% t-interval; None below two pairs.
    pub difference: Option<Interval>,
    /// The paired t-test of mean(b - a) = 0: t and its two-sided p.
    pub t: Option<f64>,
    pub p: Option<f64>,
    /// P(a run of b beats a run of a) over all their runs, ties counted half (Agarwal et al.
    /// 2021), with its 95% percentile-bootstrap interval.
    pub probability_of_improvement: Option<Interval>,
}

/// `b` against `a` on `metric`: paired by seed, and the probability of improvement.
pub fn compare(a: &[RunOutcome], b: &[RunOutcome], metric: Metric) -> Comparison {
    let values = |runs: &[RunOutcome]| -> Vec<(u64, f64)> {
        runs.iter().map(|r| (r.seed, metric.of(r))).collect()
    };
    let (a, b) = (values(a), values(b));
    let pairs = b
        .iter()
        .filter(|(seed, _)| a.iter().any(|(s, _)| s == seed))
        .count();
    let paired = inference::paired(&a, &b);
    let plain = |v: &[(u64, f64)]| v.iter().map(|(_, x)| *x).collect::<Vec<f64>>();
    Comparison {
        metric,
        pairs,
        difference: paired.map(|d| Interval {
            value: d.mean,
            low: d.low,
            high: d.high,
        }),
        t: paired.map(|d| d.t).filter(|t| t.is_finite()),
        p: paired.map(|d| d.p).filter(|p| p.is_finite()),
        probability_of_improvement: inference::probability_of_improvement(&plain(&b), &plain(&a))
            .map(Interval::from),
    }
}

/// One configuration against the baseline, among several compared at once.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FamilyComparison {
    /// The configuration compared with the baseline.
    pub config: usize,
    #[serde(flatten)]
    pub comparison: Comparison,
    /// `p` adjusted by Holm's method over the family (every configuration against the
    /// baseline), which keeps the chance of any false rejection at the level.
    pub p_holm: Option<f64>,
}

/// Every configuration but `baseline` against it on `metric`, with Holm-adjusted p-values.
pub fn compare_with(
    configs: &[Vec<RunOutcome>],
    baseline: usize,
    metric: Metric,
) -> Vec<FamilyComparison> {
    let compared: Vec<(usize, Comparison)> = (0..configs.len())
        .filter(|&c| c != baseline)
        .map(|c| (c, compare(&configs[baseline], &configs[c], metric)))
        .collect();
    let p: Vec<f64> = compared
        .iter()
        .map(|(_, c)| c.p.unwrap_or(f64::NAN))
        .collect();
    compared
        .into_iter()
        .zip(inference::holm(&p))
        .map(|((config, comparison), adjusted)| FamilyComparison {
            config,
            comparison,
            p_holm: adjusted.is_finite().then_some(adjusted),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(json: serde_json::Value) -> SweepSpec {
        serde_json::from_value(json).unwrap()
    }

    #[test]
    fn a_grid_is_every_combination_on_every_seed() {
        let plan = spec(serde_json::json!({
            "name": "cp vs ppo",
            "base": {"env": "CartPole-v1", "total_steps": 2048},
            "parameters": {
                "algorithm": {"values": ["ppo", "cp-ppo"]},
                "alpha": {"values": [0.1, 0.2, 0.3]},
            },
            "seeds": [3, 1],
        }))
        .expand()
        .unwrap();
        assert_eq!(plan.len(), 6);
        // The last parameter (by name) varies fastest.
        assert_eq!(plan[0].parameters["algorithm"], "ppo");
        assert_eq!(plan[1].parameters["alpha"], 0.2);
        assert_eq!(plan[3].parameters["algorithm"], "cp-ppo");
        for config in &plan {
            let seeds: Vec<u64> = config.jobs.iter().map(|(s, _)| *s).collect();
            assert_eq!(seeds, [3, 1]);
            for (seed, body) in &config.jobs {
                assert_eq!(body.seed, Some(*seed));
                assert_eq!(body.total_steps, Some(2048));
                assert_eq!(body.env.as_deref(), Some("CartPole-v1"));
            }
        }
    }

    #[test]
    fn a_rung_keeps_the_best_half_rounded_up_ties_to_the_lower_index() {
        let scores = [
            (0, Some(10.0)),
            (1, Some(30.0)),
            (2, None),
            (3, Some(20.0)),
            (4, Some(30.0)),
        ];
        assert_eq!(kept_at_rung(0.5, &scores), [1, 3, 4]);
        assert_eq!(
            kept_at_rung(0.2, &scores),
            [1],
            "the tie at 30 goes to config 1"
        );
        assert_eq!(kept_at_rung(0.01, &scores[..1]), [0], "at least one");
        // A configuration no seed of which reached the rung ranks below every score.
        assert_eq!(kept_at_rung(0.6, &scores[..3]), [0, 1]);
        assert_eq!(
            kept_at_rung(0.5, &[(0, Some(f64::NAN)), (1, Some(-5.0))]),
            [1]
        );
    }

    #[test]
    fn early_stopping_is_refused_where_it_cannot_work() {
        let with = |early_stopping: serde_json::Value, values: serde_json::Value| {
            spec(serde_json::json!({
                "name": "halving",
                "base": {"env": "CartPole-v1"},
                "parameters": {"alpha": {"values": values}},
                "seeds": [0, 1],
                "early_stopping": early_stopping,
            }))
            .expand()
            .map(|_| ())
            .map_err(|e| e.0)
        };
        let two = serde_json::json!([0.1, 0.2]);
        assert_eq!(
            with(serde_json::json!({"rungs": [0.25, 0.5]}), two.clone()),
            Ok(())
        );
        for (early_stopping, says) in [
            (serde_json::json!({"rungs": []}), "rungs must hold 1 to 10"),
            (
                serde_json::json!({"rungs": [0.5, 0.25]}),
                "rungs must increase",
            ),
            (serde_json::json!({"rungs": [1.0]}), "in (0, 1)"),
            (
                serde_json::json!({"rungs": [0.5], "keep": 1.0}),
                "keep must be in (0, 1)",
            ),
        ] {
            let refused = with(early_stopping, two.clone()).unwrap_err();
            assert!(refused.contains(says), "{refused}");
        }
        let refused = with(
            serde_json::json!({"rungs": [0.5]}),
            serde_json::json!([0.1]),
        );
        assert!(refused.unwrap_err().contains("nothing to compare"));
    }

    #[test]
    fn a_random_sweep_draws_the_same_configs_from_its_seed_within_the_ranges() {
        let body = serde_json::json!({
            "name": "lr",
            "base": {"env": "Pendulum-v1"},
            "parameters": {
                "learning_rate": {"min": 1e-4, "max": 1e-2, "scale": "log"},
                "n_epochs": {"min": 2, "max": 20},
                "algorithm": {"values": ["ppo", "cp-ppo"]},
            },
            "method": "random",
            "configs": 40,
            "seeds": [0],
            "sampler_seed": 7,
        });
        let plan = spec(body.clone()).expand().unwrap();
        assert_eq!(plan, spec(body).expand().unwrap(), "the same draws");
        assert_eq!(plan.len(), 40);
        let lrs: Vec<f64> = plan
            .iter()
            .map(|c| c.parameters["learning_rate"].as_f64().unwrap())
            .collect();
        assert!(lrs.iter().all(|lr| (1e-4..=1e-2).contains(lr)));
        // Log-uniform: about half of the draws below the geometric middle, 1e-3.
        let low = lrs.iter().filter(|&&lr| lr < 1e-3).count();
        assert!((10..=30).contains(&low), "{low} of 40 below 1e-3");
        for config in &plan {
            let epochs = &config.parameters["n_epochs"];
            assert!(epochs.is_u64(), "a count is drawn as an integer: {epochs}");
            assert!((2..=20).contains(&epochs.as_u64().unwrap()));
        }
    }

    #[test]
    fn variants_are_configurations_of_their_own_with_the_grid_inside_each() {
        let plan = spec(serde_json::json!({
            "name": "ablation",
            "base": {"env": "Pendulum-v1", "total_steps": 4096},
            "variants": [
                {"name": "ppo", "fields": {"algorithm": "ppo", "ent_coef": 0.05}},
                {"name": "no-conformal", "label": "CP-PPO, q = 1",
                 "fields": {"algorithm": "cp-ppo", "conformal": false}},
            ],
            "parameters": {"alpha": {"values": [0.1, 0.2]}},
            "seeds": [0, 1],
        }))
        .expand()
        .unwrap();
        assert_eq!(plan.len(), 4);
        assert_eq!(plan[1].parameters["variant"], "ppo");
        assert_eq!(plan[1].parameters["alpha"], 0.2);
        assert_eq!(plan[2].parameters["variant"], "no-conformal");
        let (_, body) = &plan[2].jobs[1];
        assert_eq!(
            (body.conformal, body.alpha, body.seed, body.ent_coef),
            (Some(false), Some(0.1), Some(1), None)
        );
        assert_eq!(
            plan[3].variant.as_ref().unwrap().label.as_deref(),
            Some("CP-PPO, q = 1")
        );
    }

    #[test]
    fn a_bad_spec_says_what_is_wrong() {
        let refused = |patch: serde_json::Value, says: &str| {
            let mut body = serde_json::json!({
                "name": "s", "base": {"env": "CartPole-v1"}, "seeds": [0, 1],
            });
            body.as_object_mut()
                .unwrap()
                .extend(patch.as_object().unwrap().clone());
            let message = spec(body).expand().unwrap_err().0;
            assert!(message.contains(says), "{message} (wanted {says})");
        };
        let values = |v: serde_json::Value| serde_json::json!({"values": v});
        refused(
            serde_json::json!({"parameters": {"learning_rat": values(serde_json::json!([0.1]))}}),
            "learning_rat is not a field",
        );
        refused(
            serde_json::json!({"parameters": {"alpha": values(serde_json::json!([]))}}),
            "the grid is empty",
        );
        refused(serde_json::json!({"seeds": []}), "at least one seed");
        refused(
            serde_json::json!({"variants": [{"name": "a", "fields": {}}, {"name": "a", "fields": {}}]}),
            "a is named twice",
        );
        refused(
            serde_json::json!({"variants": [{"name": "a", "fields": {"gama": 0.9}}]}),
            "variants: a: unknown field `gama`",
        );
        refused(serde_json::json!({"seeds": [4, 4]}), "holds 4 twice");
        refused(
            serde_json::json!({"base": {"env": "CartPole-v1", "seed": 3}}),
            "seed is set by seeds",
        );
        refused(
            serde_json::json!({"parameters": {"alpha": {"min": 0.1, "max": 0.2}}}),
            "a grid takes values",
        );
        refused(
            serde_json::json!({"method": "random", "configs": 2,
                               "parameters": {"env": {"min": 0, "max": 1}}}),
            "env is not numeric",
        );
        refused(
            serde_json::json!({"method": "random", "parameters": {}}),
            "needs configs",
        );
        refused(
            serde_json::json!({"parameters": {"alpha": values(serde_json::json!(["high"]))}}),
            "alpha",
        );
        refused(
            serde_json::json!({"parameters": {
                "alpha": values((0..40).map(|i| 0.01 * (i + 1) as f64).collect()),
                "n_cal": values((0..13).map(|i| 100 + i).collect()),
            }}),
            "a sweep holds at most 1000",
        );
    }

    fn run(seed: u64, reward: f64) -> RunOutcome {
        RunOutcome {
            seed,
            final_reward: reward,
            last3: reward - 1.0,
            coverage_online: Some(0.9),
            coverage_certified: None,
            interval_width: Some(2.0),
        }
    }

    #[test]
    fn a_summary_has_the_aggregate_and_its_interval() {
        let runs: Vec<RunOutcome> = [1.0, 2.0, 3.0, 4.0, 100.0]
            .iter()
            .enumerate()
            .map(|(i, &r)| run(i as u64, r))
            .collect();
        let s = summarize(&runs);
        assert_eq!(s.n, 5);
        assert_eq!(s.mean, Some(22.0));
        assert_eq!(s.median, Some(3.0));
        let iqm = s.iqm.unwrap();
        // floor(5 / 4) = 1 cut from each end: mean of 2, 3, 4.
        assert_eq!(iqm.value, 3.0);
        assert!(
            iqm.low <= 3.0 && iqm.high >= 3.0 && iqm.high < 100.0,
            "{iqm:?}"
        );
        assert_eq!(s.last3_mean, Some(21.0));
        assert_eq!(s.coverage_online, Some(0.9));
        assert_eq!(s.coverage_certified, None);
        assert_eq!(summarize(&[]).mean, None);
    }

    #[test]
    fn a_comparison_pairs_by_seed() {
        let a: Vec<RunOutcome> = (0..5).map(|s| run(s, 10.0 * s as f64)).collect();
        // b beats a by 1 to 5 on the same seeds, given in another order, plus an unpaired seed.
        let mut b: Vec<RunOutcome> = (0..5)
            .rev()
            .map(|s| run(s, 10.0 * s as f64 + 1.0 + s as f64))
            .collect();
        b.push(run(9, -1e6));
        let c = compare(&a, &b, Metric::FinalReward);
        assert_eq!(c.pairs, 5);
        let d = c.difference.unwrap();
        assert!((d.value - 3.0).abs() < 1e-12, "{d:?}");
        assert!(d.low > 0.0 && d.low < 3.0 && d.high > 3.0);
        assert!((c.p.unwrap() - 0.013_236).abs() < 1e-5, "the paired test");
        // Unpaired, the seeds' spread hides most of the gain: b's runs beat a's about half the
        // time (the unpaired seed loses to all).
        let poi = c.probability_of_improvement.unwrap();
        assert!(poi.value > 0.4 && poi.value < 0.7, "{poi:?}");
        assert!(poi.low <= poi.value && poi.value <= poi.high);
        assert_eq!(compare(&a[..1], &b, Metric::Last3).difference, None);
        // Against a, with another configuration too: Holm multiplies the smaller p by 2.
        let c: Vec<RunOutcome> = (0..5)
            .map(|s| run(s, 10.0 * s as f64 + [3.0, -1.0][s as usize % 2]))
            .collect();
        let family = compare_with(&[a.clone(), b.clone(), c], 0, Metric::FinalReward);
        assert_eq!(family.iter().map(|f| f.config).collect::<Vec<_>>(), [1, 2]);
        let (p1, p2) = (
            family[0].comparison.p.unwrap(),
            family[1].comparison.p.unwrap(),
        );
        assert!(p1 < p2);
        assert!((family[0].p_holm.unwrap() - 2.0 * p1).abs() < 1e-12);
        assert!((family[1].p_holm.unwrap() - p2.max(2.0 * p1)).abs() < 1e-12);
    }
}
