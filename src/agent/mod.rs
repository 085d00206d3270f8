//! The learning algorithm on burn: PPO with Stable-Baselines3 semantics and CP-PPO on the same
//! code path. Knows nothing of HTTP, SQL or tokio.

pub mod adam;
pub mod config;
pub mod conformal;
pub mod eval;
pub mod inference;
pub mod loss;
pub mod model;
pub mod ppo;
pub mod rollout;
pub mod tanh;
pub mod trainer;

pub use config::{Algorithm, BackendKind, Calibration, ConfigError, ConfigOverrides, TrainConfig};
pub use trainer::{Checkpoint, MetricPoint, Observer, Outcome, TrainError, TrainResult, Trainer};
