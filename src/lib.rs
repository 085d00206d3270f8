//! Conformalized PPO (CP-PPO): Gymnasium-faithful environments, a fair PPO with
//! Stable-Baselines3 semantics, and CP-PPO's calibrated value intervals, on burn.
//!
//! Data flows down: `env` (pure Rust) <- `agent` (burn) <- `store` (SQL) <- `worker` <- `service`
//! (HTTP).

pub mod agent;
pub mod env;
pub mod experiments;
pub mod service;
pub mod store;
pub mod worker;
