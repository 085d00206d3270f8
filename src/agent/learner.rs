//! The learner: the networks (actor, critic, uncertainty head), their optimiser and the devices
//! they run on. An update (Algorithm 1, lines 12-15, the loss of eq. 7) is the only thing that
//! changes it; acting, the critic pass and evaluation read it without autodiff.

use burn::module::Module;
use burn::tensor::Device;
use rand_chacha::ChaCha8Rng;

use super::adam::Adam;
use super::checkpoint::{Checkpoint, load_record, model_spec};
use super::config::TrainConfig;
use super::model::{ActorCritic, ModelSpec};
use super::ppo::{UpdateStats, update};
use super::rollout::RolloutBuffer;
use super::stop::StopSignal;
use super::trainer::{TrainError, device_for};

/// SB3's PPO: torch's Adam with eps 1e-5.
const ADAM_EPSILON: f32 = 1e-5;

pub struct Learner {
    /// On the autodiff device.
    model: ActorCritic,
    optim: Adam,
    spec: ModelSpec,
    infer_device: Device,
    train_device: Device,
}

impl Learner {
    /// Fresh networks, initialised from `rng` (a run's first draws), and a fresh Adam.
    pub fn new(config: &TrainConfig, rng: &mut ChaCha8Rng) -> Result<Learner, TrainError> {
        let spec = model_spec(config)?;
        let infer_device = device_for(config.backend)?;
        let train_device = infer_device.clone().autodiff();
        Ok(Learner {
            model: ActorCritic::new(&spec, rng, &train_device),
            optim: Adam::new(ADAM_EPSILON),
            spec,
            infer_device,
            train_device,
        })
    }

    /// The networks and Adam's state of a checkpoint.
    pub fn restore(&mut self, checkpoint: &Checkpoint) -> Result<(), TrainError> {
        self.model = load_record(&self.spec, checkpoint.model_record(), &self.train_device)?;
        self.optim = Adam::from_bytes(checkpoint.optimizer())
            .map_err(|e| TrainError::Checkpoint(format!("optimizer: {e}")))?;
        Ok(())
    }

    pub fn spec(&self) -> &ModelSpec {
        &self.spec
    }

    /// Where acting, the critic pass and evaluation run.
    pub fn infer_device(&self) -> &Device {
        &self.infer_device
    }

    /// The networks without autodiff.
    pub fn acting(&self) -> ActorCritic {
        self.model.valid()
    }

    /// `n_epochs` passes of minibatch SGD over the rollout at the conformal quantile `q_hat`;
    /// None when abandoned on `stop` between two minibatches.
    pub fn update(
        &mut self,
        buffer: &RolloutBuffer,
        q_hat: f64,
        config: &TrainConfig,
        rng: &mut ChaCha8Rng,
        stop: &StopSignal,
    ) -> Option<UpdateStats> {
        update(
            &mut self.model,
            &mut self.optim,
            &self.spec.policy,
            buffer,
            q_hat,
            config,
            rng,
            &self.train_device,
            stop,
        )
    }

    /// The networks as a burn record (a checkpoint's model section).
    pub fn model_bytes(&self) -> Result<Vec<u8>, TrainError> {
        Ok(self
            .model
            .clone()
            .into_record()
            .into_bytes()
            .map_err(|e| TrainError::Checkpoint(format!("{e:?}")))?
            .to_vec())
    }

    /// Adam's state (a checkpoint's optimizer section).
    pub fn optimizer_bytes(&self) -> Vec<u8> {
        self.optim.to_bytes()
    }
}
