//! Holding a task: the heartbeat that renews its lease, and the retries of a worker's writes.

use std::sync::Arc;

use super::{FIRST_RETRY_DELAY, HEARTBEAT, STORE_TRIES, WorkerContext};
use crate::agent::stop::StopSignal;
use crate::store::StoreError;
use crate::store::queue::Lease;

/// Renews a worker's lease every [`HEARTBEAT`], on the runtime rather than the worker's thread
/// (an update can run for seconds between two flushes). A cancel stored by any process cancels
/// a job's stage; a lease found lost abandons the work, whose writes the store refuses from
/// then on. Stops when dropped.
pub(super) struct Heartbeat {
    task: tokio::task::JoinHandle<()>,
}

impl Heartbeat {
    pub(super) fn start(ctx: &WorkerContext, lease: Lease, stop: Arc<StopSignal>) -> Heartbeat {
        let store = ctx.store.clone();
        let task = ctx.runtime.spawn(async move {
            let mut ticks = tokio::time::interval(HEARTBEAT);
            ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            loop {
                ticks.tick().await;
                match store.renew(lease).await {
                    Ok(true) => stop.cancel(),
                    Ok(false) => {}
                    Err(StoreError::LeaseLost) => {
                        tracing::warn!("{lease} is no longer held: stopping that work");
                        stop.abandon();
                        return;
                    }
                    Err(e) => tracing::warn!("renewing {lease} failed: {e}"),
                }
            }
        });
        Heartbeat { task }
    }
}

impl Drop for Heartbeat {
    fn drop(&mut self) {
        self.task.abort();
    }
}

/// Runs a store call from a worker thread, again after a transient failure (a database busy
/// past its timeout, no free connection), with exponential backoff.
pub(super) fn with_retries<T, F, Fut>(ctx: &WorkerContext, call: F) -> Result<T, StoreError>
where
    F: Fn() -> Fut,
    Fut: std::future::Future<Output = Result<T, StoreError>>,
{
    let mut delay = FIRST_RETRY_DELAY;
    let mut tries = 1;
    loop {
        match ctx.runtime.block_on(call()) {
            Err(e) if e.is_transient() && tries < STORE_TRIES => {
                tracing::warn!(
                    "store busy ({e}); try {tries} of {STORE_TRIES}, again in {delay:?}"
                );
                std::thread::sleep(delay);
                delay *= 2;
                tries += 1;
            }
            other => return other,
        }
    }
}
