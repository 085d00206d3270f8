//! The training loop (Algorithm 1), its metrics, checkpoints and exact resume.
//!
//! The trainer knows nothing of HTTP, SQL or tokio: it reports through an [`Observer`] and
//! honours a [`StopSignal`]. A pause stops at a rollout boundary: one in the middle of a
//! rollout rolls the envs and RNG back to the rollout's start (the networks, the optimizer and
//! the calibration window only change between rollouts), so [`Trainer::checkpoint`] is exact
//! whenever `run` has returned [`Outcome::Stopped`]. An abandon (a cancel) also stops inside the
//! update and the evaluation, within one minibatch or one env step, and leaves no checkpoint.

use std::collections::VecDeque;
use std::time::Instant;

use burn::tensor::{Tensor, TensorData};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::checkpoint::{Checkpoint, Progress, RunState};
use super::config::{Calibration, TrainConfig};
use super::conformal::{
    CalibrationSet, CalibrationTuple, Calibrator, OnlineRecord, RolloutCalibration,
};
use super::error::TrainError;
use super::eval::{EvalProtocol, Evaluation, IntervalSpec, evaluate};
use super::learner::Learner;
use super::loss::UpdateStats;
use super::model::{ActorCritic, env_action, sample_action};
use super::rollout::RolloutBuffer;
use super::stop::StopSignal;
use crate::env::{self, Action, Env, EnvError, VecEnv};

/// One metric point, emitted after every update. Field names are the same in the CLI's
/// `--json`, the service's API and stream, and the store. Coverage fields are None for a run
/// without intervals (vanilla PPO); eval fields are set on the updates that evaluated.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct MetricPoint {
    /// Env steps done (all envs).
    pub step: u64,
    /// Updates (rollouts) done.
    pub update: u64,
    /// Training episodes finished.
    pub episode: u64,
    /// Mean return of the last 100 finished training episodes (SB3's `ep_rew_mean`).
    pub train_reward: Option<f64>,
    pub eval_reward_mean: Option<f64>,
    pub eval_reward_std: Option<f64>,
    /// The conformal quantile after this update (None while infinite or without intervals).
    pub q_hat: Option<f64>,
    /// Out-of-sample coverage of this update's rollout, before it entered the window.
    pub coverage_online: Option<f64>,
    /// The same over every tuple of the run's calibrated rollouts so far: the burn-in (rollouts
    /// that met the initial q = 1, before any calibration on data) is left out.
    pub coverage_online_cumulative: Option<f64>,
    /// Median and quartiles of the per-rollout `coverage_online` over the calibrated rollouts so
    /// far: the mean hides a heavy left tail.
    #[serde(default)]
    pub coverage_online_median: Option<f64>,
    #[serde(default)]
    pub coverage_online_q25: Option<f64>,
    #[serde(default)]
    pub coverage_online_q75: Option<f64>,
    /// Share of infinite intervals over the calibrated rollouts' tuples so far.
    #[serde(default)]
    pub infinite_share: Option<f64>,
    /// In-sample coverage of the calibration window by its own q-hat.
    pub coverage_window: Option<f64>,
    /// Coverage of Monte-Carlo returns on this evaluation's episodes.
    pub coverage_eval: Option<f64>,
    /// Mean interval width 2 q sigma over this rollout (None when any interval was infinite).
    pub interval_width: Option<f64>,
    /// Median interval width over this rollout (None when it is infinite).
    #[serde(default)]
    pub interval_width_median: Option<f64>,
    /// Share of this rollout's intervals that were infinite.
    #[serde(default)]
    pub interval_infinite_share: Option<f64>,
    /// ACI's level after this rollout's last tuple (alpha in the other modes).
    pub alpha_t: Option<f64>,
    pub entropy: f64,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub uncertainty_loss: Option<f64>,
    pub beta_mean: Option<f64>,
    pub clip_fraction: f64,
    pub approx_kl: f64,
    /// Training env steps per second of training wall time (evaluation excluded), cumulative.
    pub steps_per_second: f64,
}

/// The summary of a finished run (the last line of `cp-ppo train --json`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct TrainResult {
    pub env: String,
    pub algorithm: String,
    pub seed: u64,
    pub total_steps: u64,
    pub episodes: u64,
    /// The last evaluation's mean return (paper 5.1: "final reported reward").
    pub final_reward: f64,
    pub final_reward_std: f64,
    /// Online coverage over the calibrated rollouts (burn-in left out), as `MetricPoint`'s
    /// `coverage_online_cumulative`; the next four are its spread, as there.
    pub coverage_online: Option<f64>,
    #[serde(default)]
    pub coverage_online_median: Option<f64>,
    #[serde(default)]
    pub coverage_online_q25: Option<f64>,
    #[serde(default)]
    pub coverage_online_q75: Option<f64>,
    #[serde(default)]
    pub infinite_share: Option<f64>,
    pub coverage_window: Option<f64>,
    pub coverage_eval: Option<f64>,
    pub q_hat: Option<f64>,
    /// Mean width over the last rollout.
    pub interval_width: Option<f64>,
    /// Median over the calibrated rollouts of each rollout's median width.
    #[serde(default)]
    pub interval_width_median: Option<f64>,
    pub steps_per_second: f64,
    pub wall_seconds: f64,
    /// With `compare_calibrations`: the online record of every calibration on this run's
    /// stream, the run's own first.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub calibrations: Vec<CalibrationReport>,
}

/// One calibration's online record on a run's stream.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CalibrationReport {
    pub calibration: Calibration,
    pub calibration_set: CalibrationSet,
    #[serde(flatten)]
    pub online: OnlineRecord,
}

/// How a call to [`Trainer::run`] ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Boxed: the summary is large beside the other variants.
    Finished(Box<TrainResult>),
    /// A stop was raised; the trainer sits at the last rollout boundary.
    Stopped,
    /// An abandon was raised inside an update or an evaluation: the trainer's state is half
    /// updated and [`Trainer::checkpoint`] refuses it.
    Abandoned,
}

/// What the trainer reports while it runs.
pub trait Observer {
    fn metric(&mut self, _point: &MetricPoint) {}
    /// A checkpoint taken after an evaluation (and at the end).
    fn checkpoint(&mut self, _checkpoint: &Checkpoint, _evaluation: &Evaluation) {}
}

/// An observer that ignores everything.
pub struct NoObserver;
impl Observer for NoObserver {}

/// An env's refusal of a non-finite action means the policy diverged (finite weights can still
/// overflow to an infinite mean); any other env error stays one.
fn diverged_or(error: EnvError, step: u64) -> TrainError {
    match error {
        EnvError::NonFinite { what: "action", .. } => TrainError::Diverged {
            step,
            what: "policy's action",
        },
        other => TrainError::Env(other),
    }
}

/// A CP-PPO (or PPO) training run.
pub struct Trainer {
    run: RunState,
    learner: Learner,
    envs: VecEnv,
    eval_env: Box<dyn Env>,
    buffer: RolloutBuffer,
    /// Mean interval width of the latest rollout (for the summary).
    last_width: Option<f64>,
    /// `run` returned [`Outcome::Abandoned`]: the state is not a rollout boundary's.
    abandoned: bool,
}

/// With `compare_calibrations`, a calibrator for every other (method, set), in a fixed order.
fn compared_calibrators(config: &TrainConfig) -> Vec<Calibrator> {
    if !(config.compare_calibrations && config.measures_coverage()) {
        return Vec::new();
    }
    Calibration::ALL
        .into_iter()
        .flat_map(|c| CalibrationSet::ALL.map(|s| (c, s)))
        .filter(|&pair| pair != (config.calibration, config.calibration_set))
        .map(|(c, s)| Calibrator::new(config.calibrator_config_for(c, s)))
        .collect()
}

/// Window of finished training episodes behind `train_reward`.
const RECENT_EPISODES: usize = 100;

impl Trainer {
    /// A fresh run: networks initialised from `config.seed`, envs seeded `seed + i`.
    pub fn new(config: TrainConfig) -> Result<Trainer, TrainError> {
        config.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let learner = Learner::new(&config, &mut rng)?;
        let mut envs = VecEnv::new(&config.env, &config.env_options, config.n_envs)?;
        let obs = envs.reset(Some(config.seed))?;
        let spec = learner.spec();
        Ok(Trainer {
            buffer: RolloutBuffer::new(
                config.n_steps,
                config.n_envs,
                spec.obs_dim,
                spec.policy.action_width(),
            ),
            eval_env: env::make_with(&config.env, &config.env_options)?,
            envs,
            learner,
            last_width: None,
            abandoned: false,
            run: RunState {
                progress: Progress::default(),
                rng,
                calibrator: config
                    .measures_coverage()
                    .then(|| Calibrator::new(config.calibrator_config())),
                compared: compared_calibrators(&config),
                obs,
                starts: vec![true; config.n_envs],
                recent_returns: VecDeque::new(),
                last_evaluation: None,
                config,
            },
        })
    }

    /// Continues a run from a checkpoint: the rest of the run is the same as if it had not stopped.
    pub fn resume(checkpoint: &Checkpoint) -> Result<Trainer, TrainError> {
        let mut saved = checkpoint.saved_run()?;
        let mut trainer = Trainer::new(saved.run.config.clone())?;
        trainer.learner.restore(checkpoint)?;
        if trainer.envs.is_remote() {
            // A remote env has no snapshot: fresh episodes, seeded apart from the first ones
            // (env i of the first reset is seed + i, these are seed + steps + i).
            let seed = saved.run.config.seed.wrapping_add(saved.run.progress.steps);
            saved.run.obs = trainer.envs.reset(Some(seed))?;
            saved.run.starts = vec![true; trainer.envs.num_envs()];
        } else {
            trainer.envs.restore(&saved.envs)?;
        }
        trainer.run = saved.run;
        Ok(trainer)
    }

    pub fn config(&self) -> &TrainConfig {
        &self.run.config
    }

    /// Whether the envs have a snapshot, so that a resumed run continues their episodes exactly
    /// (false for a remote env: a resumed run starts fresh episodes).
    pub fn has_env_snapshot(&self) -> bool {
        !self.envs.is_remote()
    }

    pub fn progress(&self) -> &Progress {
        &self.run.progress
    }

    /// The run's full state at the current rollout boundary.
    pub fn checkpoint(&self) -> Result<Checkpoint, TrainError> {
        if self.abandoned {
            return Err(TrainError::Checkpoint(
                "the run was abandoned inside an update: its state is not checkpointable".into(),
            ));
        }
        Checkpoint::of_run(
            &self.run,
            self.envs.snapshot(),
            self.learner.model_bytes()?,
            self.learner.optimizer_bytes(),
        )
    }

    /// Trains until `total_steps` (rounded up to whole rollouts, as SB3) or until `stop`.
    pub fn run(
        &mut self,
        observer: &mut dyn Observer,
        stop: &StopSignal,
    ) -> Result<Outcome, TrainError> {
        let eval_interval = self.run.config.eval_interval();
        while self.run.progress.steps < self.run.config.total_steps {
            let started = Instant::now();
            let Some(finished) = self.collect_rollout(stop)? else {
                return Ok(Outcome::Stopped);
            };
            let calibration = self.calibrate(finished.len());
            let Some(stats) = self.learn(stop) else {
                self.abandoned = true;
                return Ok(Outcome::Abandoned);
            };
            // Before its metric point: a NaN is never reported, stored or checkpointed. The
            // statistics are of the parameters before the last optimizer step; the actor's
            // weights after it are checked too, before evaluation or the next rollout act.
            let diverged = stats.non_finite().or_else(|| {
                (!self.learner.acting().host_actor().is_finite()).then_some("policy network")
            });
            if let Some(what) = diverged {
                return Err(TrainError::Diverged {
                    step: self.run.progress.steps + self.run.config.rollout_size() as u64,
                    what,
                });
            }
            self.run.progress.steps += self.run.config.rollout_size() as u64;
            self.run.progress.updates += 1;
            self.run.progress.episodes += finished.len() as u64;
            for r in finished {
                if self.run.recent_returns.len() == RECENT_EPISODES {
                    self.run.recent_returns.pop_front();
                }
                self.run.recent_returns.push_back(r);
            }
            let train_time = started.elapsed().as_secs_f64();
            self.run.progress.train_seconds += train_time;
            let mut point = self.metric_point(&stats, calibration);
            self.last_width = point.interval_width;

            let due = self.run.progress.steps / eval_interval > self.run.progress.evaluations
                || self.run.progress.steps >= self.run.config.total_steps;
            let evaluation = if due {
                let Some(evaluation) = self.evaluate(stop)? else {
                    self.abandoned = true;
                    return Ok(Outcome::Abandoned);
                };
                point.eval_reward_mean = Some(evaluation.reward_mean);
                point.eval_reward_std = Some(evaluation.reward_std);
                point.coverage_eval = evaluation.coverage_eval;
                self.run.progress.evaluations = self.run.progress.steps / eval_interval;
                self.run.last_evaluation = Some(evaluation.clone());
                Some(evaluation)
            } else {
                None
            };
            self.run.progress.wall_seconds += started.elapsed().as_secs_f64();
            // The point before its checkpoint: whoever persists both commits them together.
            observer.metric(&point);
            if let Some(evaluation) = evaluation {
                observer.checkpoint(&self.checkpoint()?, &evaluation);
            }
        }
        Ok(Outcome::Finished(Box::new(self.result())))
    }

    /// Algorithm 1 line 3: n_steps steps of every env with the current policy, without autodiff.
    /// Returns the returns of the episodes finished, or None (rolled back) on any stop.
    fn collect_rollout(&mut self, stop: &StopSignal) -> Result<Option<Vec<f64>>, TrainError> {
        let rollback = (
            self.envs.snapshot(),
            self.run.rng.clone(),
            self.run.obs.clone(),
            self.run.starts.clone(),
        );
        let model = self.learner.acting();
        let actor = model.host_actor();
        let n_envs = self.run.config.n_envs;
        let head_dim = self.learner.spec().policy.head_dim();
        self.buffer.clear();
        let mut finished = Vec::new();
        // Time-limit cuts (truncated, not terminated): buffer index and final observation.
        let mut truncations: Vec<(usize, Vec<f32>)> = Vec::new();
        for _ in 0..self.run.config.n_steps {
            if stop.is_raised() {
                let (envs, rng, obs, starts) = rollback;
                // Remote envs cannot go back; the run stops here, and resumes with fresh
                // episodes from the checkpoint this rollback leaves exact otherwise.
                if !self.envs.is_remote() {
                    self.envs.restore(&envs)?;
                }
                (self.run.rng, self.run.obs, self.run.starts) = (rng, obs, starts);
                return Ok(None);
            }
            // Acting needs only the actor; V and sigma come in one batched pass afterwards.
            let policy_out = actor.policy(&self.run.obs, n_envs);
            let mut env_actions = Vec::with_capacity(n_envs);
            for row in policy_out.chunks(head_dim) {
                let sampled = sample_action(
                    &self.learner.spec().policy,
                    row,
                    &actor.log_std,
                    false,
                    &mut self.run.rng,
                );
                self.buffer.actions.extend_from_slice(&sampled.stored);
                self.buffer.log_probs.push(sampled.log_prob);
                env_actions.push(sampled.env_action);
            }
            let actions: Vec<Action<'_>> = env_actions
                .iter()
                .map(|a| env_action(&self.learner.spec().policy, a))
                .collect();
            let step = self
                .envs
                .step(&actions)
                .map_err(|e| diverged_or(e, self.run.progress.steps))?;
            for e in 0..n_envs {
                if step.truncated[e]
                    && !step.terminated[e]
                    && let Some(final_obs) = &step.final_obs[e]
                {
                    truncations.push((self.buffer.rewards.len() + e, final_obs.clone()));
                }
            }
            self.buffer.obs.extend_from_slice(&self.run.obs);
            self.buffer
                .rewards
                .extend(step.rewards.iter().map(|&r| r as f32));
            self.buffer
                .episode_starts
                .extend_from_slice(&self.run.starts);
            for e in 0..n_envs {
                self.run.starts[e] = step.terminated[e] || step.truncated[e];
            }
            finished.extend(step.finished.iter().map(|f| f.episode_return));
            self.run.obs = step.obs;
        }
        self.evaluate_critic(&model, &truncations);
        Ok(Some(finished))
    }

    /// V and sigma of every rollout state, of the state after the last step and of the final
    /// states of time-limit cuts, in one forward; then SB3's bootstrap of the cuts
    /// (reward += gamma * V(final observation)) and GAE.
    fn evaluate_critic(&mut self, model: &ActorCritic, truncations: &[(usize, Vec<f32>)]) {
        let (n, n_envs) = (self.buffer.len(), self.run.config.n_envs);
        let mut rows = self.buffer.obs.clone();
        rows.extend_from_slice(&self.run.obs);
        for (_, final_obs) in truncations {
            rows.extend_from_slice(final_obs);
        }
        let total = n + n_envs + truncations.len();
        let (values, sigmas) = model.critic_host(self.host_tensor(&rows, total));
        let gamma = self.run.config.gamma as f32;
        for (k, (index, _)) in truncations.iter().enumerate() {
            self.buffer.rewards[*index] += gamma * values[n + n_envs + k];
        }
        self.buffer.values = values[..n].to_vec();
        self.buffer.sigmas = match sigmas {
            Some(mut s) => {
                s.truncate(n);
                s
            }
            None => vec![1.0; n],
        };
        self.buffer.compute_returns_and_advantage(
            &values[n..n + n_envs],
            &self.run.starts,
            gamma,
            self.run.config.gae_lambda as f32,
        );
    }

    /// Algorithm 1 lines 5-11: the rollout's (V, G, sigma) enter the window; q-hat follows.
    fn calibrate(&mut self, finished_episodes: usize) -> Option<RolloutCalibration> {
        let calibrator = self.run.calibrator.as_mut()?;
        let tuples: Vec<CalibrationTuple> = (0..self.buffer.len())
            .map(|i| CalibrationTuple {
                value: self.buffer.values[i],
                target: self.buffer.returns[i],
                sigma: self.buffer.sigmas[i],
            })
            .collect();
        for other in &mut self.run.compared {
            other.observe_rollout(&tuples, finished_episodes);
        }
        Some(calibrator.observe_rollout(&tuples, finished_episodes))
    }

    /// Algorithm 1 lines 12-15 at the q-hat in force; None when abandoned inside the update.
    fn learn(&mut self, stop: &StopSignal) -> Option<UpdateStats> {
        let q_hat = self.run.calibrator.as_ref().map_or(1.0, Calibrator::q_hat);
        self.learner.update(
            &self.buffer,
            q_hat,
            &self.run.config,
            &mut self.run.rng,
            stop,
        )
    }

    /// None when abandoned inside the evaluation.
    fn evaluate(&mut self, stop: &StopSignal) -> Result<Option<Evaluation>, TrainError> {
        let model = self.learner.acting();
        let intervals = self.run.calibrator.as_ref().map(|c| IntervalSpec {
            q_hat: c.q_hat(),
            gamma: self.run.config.gamma,
        });
        evaluate(
            &model,
            &self.learner.spec().policy,
            self.eval_env.as_mut(),
            &EvalProtocol {
                episodes: self.run.config.eval_episodes,
                seed_base: self.run.config.eval_seeds.base(self.run.config.seed),
                intervals: intervals.as_ref(),
            },
            self.learner.infer_device(),
            stop,
        )
        .map_err(|e| diverged_or(e, self.run.progress.steps))
    }

    /// Rows of observations as a tensor on the inference device.
    fn host_tensor(&self, rows: &[f32], count: usize) -> Tensor<2> {
        Tensor::from_data(
            TensorData::new(rows.to_vec(), [count, self.learner.spec().obs_dim]),
            self.learner.infer_device(),
        )
    }

    fn metric_point(
        &self,
        stats: &UpdateStats,
        calibration: Option<RolloutCalibration>,
    ) -> MetricPoint {
        let finite = |x: f64| x.is_finite().then_some(x);
        let calibrator = self.run.calibrator.as_ref();
        let online = calibrator
            .map(Calibrator::online_record)
            .unwrap_or_default();
        MetricPoint {
            step: self.run.progress.steps,
            update: self.run.progress.updates,
            episode: self.run.progress.episodes,
            train_reward: (!self.run.recent_returns.is_empty()).then(|| {
                self.run.recent_returns.iter().sum::<f64>() / self.run.recent_returns.len() as f64
            }),
            eval_reward_mean: None,
            eval_reward_std: None,
            q_hat: calibrator.and_then(|c| finite(c.q_hat())),
            coverage_online: calibration.and_then(|c| finite(c.coverage_online)),
            coverage_online_cumulative: online.coverage,
            coverage_online_median: online.coverage_median,
            coverage_online_q25: online.coverage_q25,
            coverage_online_q75: online.coverage_q75,
            infinite_share: online.infinite_share,
            coverage_window: calibrator.and_then(Calibrator::coverage_window),
            coverage_eval: None,
            interval_width: calibration.and_then(|c| finite(c.mean_width)),
            interval_width_median: calibration.and_then(|c| finite(c.median_width)),
            interval_infinite_share: calibration
                .map(|c| c.infinite_share)
                .filter(|s| !s.is_nan()),
            alpha_t: calibrator.map(Calibrator::alpha_t),
            entropy: stats.entropy,
            policy_loss: stats.policy_loss,
            value_loss: stats.value_loss,
            uncertainty_loss: stats.uncertainty_loss,
            beta_mean: stats.beta_mean,
            clip_fraction: stats.clip_fraction,
            approx_kl: stats.approx_kl,
            steps_per_second: self.run.progress.steps as f64
                / self.run.progress.train_seconds.max(1e-9),
        }
    }

    fn result(&self) -> TrainResult {
        let finite = |x: f64| x.is_finite().then_some(x);
        let calibrator = self.run.calibrator.as_ref();
        let online = calibrator
            .map(Calibrator::online_record)
            .unwrap_or_default();
        let last = self.run.last_evaluation.as_ref();
        let report = |c: &Calibrator| CalibrationReport {
            calibration: c.config().mode.kind(),
            calibration_set: c.config().set,
            online: c.online_record(),
        };
        TrainResult {
            env: self.run.config.env.clone(),
            algorithm: self.run.config.algorithm.name().to_string(),
            seed: self.run.config.seed,
            total_steps: self.run.progress.steps,
            episodes: self.run.progress.episodes,
            final_reward: last.map_or(f64::NAN, |e| e.reward_mean),
            final_reward_std: last.map_or(f64::NAN, |e| e.reward_std),
            coverage_online: online.coverage,
            coverage_online_median: online.coverage_median,
            coverage_online_q25: online.coverage_q25,
            coverage_online_q75: online.coverage_q75,
            infinite_share: online.infinite_share,
            coverage_window: calibrator.and_then(Calibrator::coverage_window),
            coverage_eval: last.and_then(|e| e.coverage_eval),
            q_hat: calibrator.and_then(|c| finite(c.q_hat())),
            interval_width: self.last_width,
            interval_width_median: online.width_median,
            steps_per_second: self.run.progress.steps as f64
                / self.run.progress.train_seconds.max(1e-9),
            wall_seconds: self.run.progress.wall_seconds,
            calibrations: if self.run.compared.is_empty() {
                Vec::new()
            } else {
                calibrator
                    .into_iter()
                    .chain(&self.run.compared)
                    .map(report)
                    .collect()
            },
        }
    }
}
