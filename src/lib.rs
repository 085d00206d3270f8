//! Conformalized PPO (CP-PPO): Gymnasium-faithful environments, a fair PPO with
//! Stable-Baselines3 semantics, and CP-PPO's calibrated value intervals, on burn.
//!
//! Data flows down: `env` (pure Rust) <- `agent` (burn).

pub mod agent;
pub mod env;
