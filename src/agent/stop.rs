//! How a caller asks a training run or a certification to stop, from another thread.
//!
//! Two kinds of stop, because they want different things of the run's state:
//! - a **pause** (a server shutting down) stops at the next point where the state is exact, a
//!   rollout boundary, so that a checkpoint taken then resumes bit-identically. It can wait for
//!   the update in progress.
//! - an **abandon** (a cancel, or a shutdown whose grace ran out) stops as soon as the loop
//!   looks: between two env steps, two minibatches or two evaluation steps. The run's state is
//!   then half-updated and is not checkpointed; a job stopped so resumes, if at all, from its
//!   latest stored checkpoint, as after a crash.

use std::sync::atomic::{AtomicU8, Ordering};

/// A stop request, raised by any thread and read by the run between steps. Raising one kind
/// never lowers a stronger one already raised (a cancel stays a cancel through a shutdown).
#[derive(Debug, Default)]
pub struct StopSignal(AtomicU8);

const RUNNING: u8 = 0;
const PAUSE: u8 = 1;
const ABANDON: u8 = 2;
const CANCEL: u8 = 3;

impl StopSignal {
    /// A signal raised as a pause from the start (work claimed while the server shuts down).
    pub fn paused() -> StopSignal {
        StopSignal(AtomicU8::new(PAUSE))
    }

    /// Stop at the next rollout boundary, resumably.
    pub fn pause(&self) {
        self.raise(PAUSE);
    }

    /// Stop now; the run will be resumed from its stored checkpoint, not from here.
    pub fn abandon(&self) {
        self.raise(ABANDON);
    }

    /// Stop now, for good: the run's owner asked for it.
    pub fn cancel(&self) {
        self.raise(CANCEL);
    }

    /// Any stop was asked for.
    pub fn is_raised(&self) -> bool {
        self.level() != RUNNING
    }

    /// A stop that does not wait for an exact state was asked for.
    pub fn is_abandoned(&self) -> bool {
        self.level() >= ABANDON
    }

    /// The run's owner cancelled it.
    pub fn is_cancelled(&self) -> bool {
        self.level() == CANCEL
    }

    fn raise(&self, level: u8) {
        self.0.fetch_max(level, Ordering::Relaxed);
    }

    fn level(&self) -> u8 {
        self.0.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stronger_stop_is_never_lowered() {
        let stop = StopSignal::default();
        assert!(!stop.is_raised());
        stop.pause();
        assert!(stop.is_raised() && !stop.is_abandoned());
        stop.cancel();
        stop.pause();
        stop.abandon();
        assert!(stop.is_cancelled() && stop.is_abandoned());
        let shutdown = StopSignal::paused();
        shutdown.abandon();
        assert!(shutdown.is_abandoned() && !shutdown.is_cancelled());
    }
}
