//! The errors of a run: its config, its env, its backend, its checkpoint, or a divergence.

use super::config::{BackendKind, ConfigError};
use crate::env::EnvError;

/// Errors of a training run.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error("backend '{0:?}' is not compiled into this binary (build with --features {feature})", feature = backend_feature(*.0))]
    BackendUnavailable(BackendKind),
    #[error("invalid checkpoint: {0}")]
    Checkpoint(String),
    #[error(
        "diverged at step {step}: the {what} is not a finite number after an update (a smaller \
         learning_rate or max_grad_norm may help); the metrics and checkpoints before it are kept"
    )]
    Diverged { step: u64, what: &'static str },
}

fn backend_feature(kind: BackendKind) -> &'static str {
    match kind {
        BackendKind::Flex => "flex",
        BackendKind::Ndarray => "ndarray",
    }
}
