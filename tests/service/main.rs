//! The service over real HTTP and a real WebSocket: a server on a random port with a fresh
//! database per test (SQLite, or PostgreSQL with CP_PPO_TEST_POSTGRES=1), one module per
//! resource, and the hardening against careless and hostile use. One test binary, so that burn
//! is linked once for all of them.

mod api;
mod calibrations;
use test_database as database;
#[path = "../common/env_server.rs"]
mod env_server;
mod envs;
mod hardening;
mod jobs;
mod models;
mod monitoring;
mod predict;
mod stream;
mod support;
mod sweeps;
