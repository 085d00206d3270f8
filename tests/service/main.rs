//! The service over real HTTP and a real WebSocket: a server on a random port with a fresh
//! SQLite file per test, one module per resource, and the hardening against careless and
//! hostile use. One test binary, so that burn is linked once for all of them.

mod api;
mod calibrations;
mod hardening;
mod jobs;
mod predict;
mod stream;
mod support;
