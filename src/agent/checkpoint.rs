//! The checkpoint format: `CPPOCKP1`, then three length-prefixed sections: the run's state as
//! JSON (with its envs' snapshot), the networks as a burn record, and Adam's state. A
//! checkpoint taken at a rollout boundary resumes a run bit-identically.

use std::collections::VecDeque;

use burn::module::Module;
use burn::store::ModuleRecord;
use burn::tensor::{Bytes, Device};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::config::TrainConfig;
use super::conformal::Calibrator;
use super::error::TrainError;
use super::eval::Evaluation;
use super::model::{ActorCritic, ModelSpec};
use crate::env;

/// Counters that place a run in time.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    pub steps: u64,
    pub updates: u64,
    pub episodes: u64,
    pub evaluations: u64,
    /// Training wall time so far (rollouts and updates, evaluation excluded).
    pub train_seconds: f64,
    /// Wall time so far, evaluation included.
    pub wall_seconds: f64,
}

/// Everything of a run but its networks, optimizer and envs: what the loop reads and advances,
/// and, with the envs' snapshot, the JSON section of a checkpoint.
#[derive(Clone, Serialize, Deserialize)]
pub struct RunState {
    pub config: TrainConfig,
    pub progress: Progress,
    /// The run's one stream: network init, then action sampling and minibatch order.
    pub rng: ChaCha8Rng,
    /// The calibration window and q-hat (eq. 4-5); None for a run without intervals.
    pub calibrator: Option<Calibrator>,
    /// With `compare_calibrations`: every other method and set, fed the same tuples.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub compared: Vec<Calibrator>,
    /// The envs' current observations, and which of them start an episode.
    pub obs: Vec<f32>,
    pub starts: Vec<bool>,
    /// Returns of the last finished training episodes (for `train_reward`).
    pub recent_returns: VecDeque<f64>,
    pub last_evaluation: Option<Evaluation>,
}

/// A checkpoint's JSON section, read: the run's state and its envs' snapshot (their RNGs and
/// physics).
pub(super) struct SavedRun {
    pub run: RunState,
    pub envs: serde_json::Value,
}

/// The snapshot's key beside the run's own fields.
#[derive(Deserialize)]
struct SavedEnvs {
    envs: serde_json::Value,
}

const CHECKPOINT_MAGIC: &[u8; 8] = b"CPPOCKP1";

/// A serialised trainer: networks (burn record), Adam state, and the rest as JSON.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    pub step: u64,
    pub eval_reward: Option<f64>,
    /// The run's configuration, parsed once from `state`.
    config: TrainConfig,
    state: Vec<u8>,
    model: Vec<u8>,
    optimizer: Vec<u8>,
}

impl Checkpoint {
    /// `CPPOCKP1` then three length-prefixed (u64 little-endian) sections: state, model, optimizer.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out =
            Vec::with_capacity(32 + self.state.len() + self.model.len() + self.optimizer.len());
        out.extend_from_slice(CHECKPOINT_MAGIC);
        for section in [&self.state, &self.model, &self.optimizer] {
            out.extend_from_slice(&(section.len() as u64).to_le_bytes());
            out.extend_from_slice(section);
        }
        out
    }

    pub fn from_bytes(bytes: &[u8]) -> Result<Checkpoint, TrainError> {
        let bad = |what: &str| TrainError::Checkpoint(what.to_string());
        let rest = bytes
            .strip_prefix(CHECKPOINT_MAGIC)
            .ok_or_else(|| bad("not a cp-ppo checkpoint"))?;
        let mut sections = Vec::with_capacity(3);
        let mut at = 0usize;
        for _ in 0..3 {
            let len_bytes: [u8; 8] = rest
                .get(at..at + 8)
                .and_then(|s| s.try_into().ok())
                .ok_or_else(|| bad("truncated"))?;
            let len = u64::from_le_bytes(len_bytes) as usize;
            at += 8;
            let section = rest
                .get(at..at.saturating_add(len))
                .ok_or_else(|| bad("truncated"))?;
            sections.push(section.to_vec());
            at += len;
        }
        let optimizer = sections.pop().unwrap_or_default();
        let model = sections.pop().unwrap_or_default();
        let state = sections.pop().unwrap_or_default();
        // The run's fields only: the envs' snapshot is read when a run resumes.
        let run = parse_run(&state)?;
        Ok(Checkpoint {
            step: run.progress.steps,
            eval_reward: run.last_evaluation.as_ref().map(|e| e.reward_mean),
            config: run.config,
            state,
            model,
            optimizer,
        })
    }

    /// The run's configuration.
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }

    /// The networks, loaded for inference on `device`.
    pub fn load_model(&self, device: &Device) -> Result<(ActorCritic, ModelSpec), TrainError> {
        let spec = model_spec(&self.config)?;
        let model = load_record(&spec, &self.model, device)?;
        Ok((model, spec))
    }

    /// q-hat and the window size at the time of the checkpoint (None without intervals).
    pub fn calibration(&self) -> Result<Option<Calibrator>, TrainError> {
        Ok(parse_run(&self.state)?.calibrator)
    }

    pub(super) fn saved_run(&self) -> Result<SavedRun, TrainError> {
        parse_saved_run(&self.state)
    }

    /// The optimizer's section.
    pub(super) fn optimizer(&self) -> &[u8] {
        &self.optimizer
    }

    /// The networks' section (a burn record).
    pub(super) fn model_record(&self) -> &[u8] {
        &self.model
    }

    /// A checkpoint of a run at a rollout boundary: its state, its envs, its learner.
    pub(super) fn of_run(
        run: &RunState,
        envs: serde_json::Value,
        model: Vec<u8>,
        optimizer: Vec<u8>,
    ) -> Result<Checkpoint, TrainError> {
        Ok(Checkpoint {
            step: run.progress.steps,
            eval_reward: run.last_evaluation.as_ref().map(|e| e.reward_mean),
            config: run.config.clone(),
            state: state_json(run, &envs)?,
            model,
            optimizer,
        })
    }
}

/// The run's fields and `envs` side by side in one JSON object, as the format's first version
/// wrote them. (serde's `flatten` would say so in one attribute, but it buffers the values and
/// cannot carry the RNG's u128 counters.)
fn state_json(run: &RunState, envs: &serde_json::Value) -> Result<Vec<u8>, TrainError> {
    let failed = |e: serde_json::Error| TrainError::Checkpoint(e.to_string());
    let mut json = serde_json::to_vec(run).map_err(failed)?;
    // `{"config":...,"last_evaluation":...}`: reopen the object after its last field.
    json.pop();
    json.extend_from_slice(b",\"envs\":");
    serde_json::to_writer(&mut json, envs).map_err(failed)?;
    json.push(b'}');
    Ok(json)
}

fn state_error(e: serde_json::Error) -> TrainError {
    TrainError::Checkpoint(format!("state: {e}"))
}

/// The run's fields of the JSON section (the envs' key is skipped).
fn parse_run(state: &[u8]) -> Result<RunState, TrainError> {
    serde_json::from_slice(state).map_err(state_error)
}

/// Each part reads the keys it knows and skips the other's.
fn parse_saved_run(state: &[u8]) -> Result<SavedRun, TrainError> {
    let SavedEnvs { envs } = serde_json::from_slice(state).map_err(state_error)?;
    Ok(SavedRun {
        run: parse_run(state)?,
        envs,
    })
}

pub(super) fn model_spec(config: &TrainConfig) -> Result<ModelSpec, TrainError> {
    let description = env::describe(&config.env, &config.env_options)?;
    Ok(ModelSpec::of(config, &description))
}

pub(super) fn load_record(
    spec: &ModelSpec,
    bytes: &[u8],
    device: &Device,
) -> Result<ActorCritic, TrainError> {
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes.to_vec()))
        .map_err(|e| TrainError::Checkpoint(format!("model: {e:?}")))?;
    // The shapes come from the config; the weights (and parameter ids) from the record.
    let mut scratch = ChaCha8Rng::seed_from_u64(0);
    ActorCritic::new(spec, &mut scratch, device)
        .try_load_record(record)
        .map_err(|e| TrainError::Checkpoint(format!("model: {e:?}")))
}
