//! Conformalized PPO (CP-PPO): Gymnasium-faithful environments, a fair PPO with
//! Stable-Baselines3 semantics, and CP-PPO's calibrated value intervals, on burn.
//!
//! Data flows down: `env` (pure Rust) <- `agent` (burn) <- `store` (SQL) <- `events` (the
//! stream's messages and their notifier) <- `worker` <- `service` (HTTP).

pub mod agent;
pub mod env;
pub mod events;
pub mod experiments;
pub mod names;
pub mod service;
pub mod store;
pub mod worker;

/// burn allocates a buffer for every tensor op; with tensors of a few KB, glibc's malloc and
/// free were about 15% of a training run. Declared here so that the binary, the tests and the
/// benchmarks all measure the same allocator.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
