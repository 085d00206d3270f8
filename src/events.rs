//! Live job events, from the workers to the stream subscribers.
//!
//! Workers reach subscribers only through the store (history) and a [`Notifier`] (news), never
//! through memory only one process has: with PostgreSQL the same trait is implemented over
//! LISTEN/NOTIFY. Events are published after the data they announce is committed, so a
//! subscriber that reads the history and then follows the events misses nothing.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};
use tokio::sync::broadcast;

use crate::agent::trainer::{MetricPoint, TrainResult};
use crate::store::JobStatus;
use crate::store::calibrations::CalibrationRecord;
use crate::store::jobs::{JobId, JobRecord};
use crate::store::metrics::CheckpointInfo;

/// One WebSocket message of `GET /jobs/{id}/stream`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum StreamMessage {
    /// A metric point (one per update), with all fields of `MetricPoint`.
    Metric(MetricPoint),
    /// The job's state; the last message of a stream is a terminal status.
    Status(StatusEvent),
    /// A checkpoint was stored.
    Checkpoint(CheckpointInfo),
    /// A certified calibration of one of the job's checkpoints started, made progress or ended.
    /// (Boxed: a record with its summary is the largest message by far, and every message of
    /// a job's channel is as large as the largest.)
    Calibration(Box<CalibrationRecord>),
    /// A line of the job's log.
    Log { message: String },
    /// This subscriber fell behind and `missed` events were dropped for it; the stream
    /// re-sends the metric history since the last point it delivered.
    Lagged { missed: u64 },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct StatusEvent {
    pub status: JobStatus,
    pub steps_done: u64,
    pub total_steps: u64,
    pub error: Option<String>,
    pub result: Option<TrainResult>,
}

impl From<&JobRecord> for StatusEvent {
    /// The job's status as stored.
    fn from(job: &JobRecord) -> Self {
        StatusEvent {
            status: job.status,
            steps_done: job.steps_done,
            total_steps: job.config.total_steps,
            error: job.error.clone(),
            result: job.result.clone(),
        }
    }
}

/// Publishes job events and lets subscribers follow one job.
pub trait Notifier: Send + Sync + 'static {
    fn publish(&self, job_id: JobId, message: StreamMessage);
    fn subscribe(&self, job_id: JobId) -> Subscription;
    /// The job ended: no more events; subscribers drain what is buffered, then see the end.
    fn close(&self, job_id: JobId);
}

/// One subscriber's events of one job. Dropping the last subscription of a job frees the
/// job's channel: a notifier holds channels only for jobs someone is watching.
pub struct Subscription {
    receiver: Option<broadcast::Receiver<Arc<StreamMessage>>>,
    release: Option<Box<dyn FnOnce() + Send>>,
}

impl Subscription {
    pub async fn recv(&mut self) -> Result<Arc<StreamMessage>, broadcast::error::RecvError> {
        match self.receiver.as_mut() {
            Some(receiver) => receiver.recv().await,
            None => Err(broadcast::error::RecvError::Closed),
        }
    }

    pub fn try_recv(&mut self) -> Result<Arc<StreamMessage>, broadcast::error::TryRecvError> {
        match self.receiver.as_mut() {
            Some(receiver) => receiver.try_recv(),
            None => Err(broadcast::error::TryRecvError::Closed),
        }
    }
}

impl Drop for Subscription {
    fn drop(&mut self) {
        // The receiver first, so that the release counts the receivers left without it.
        self.receiver.take();
        if let Some(release) = self.release.take() {
            release();
        }
    }
}

type Channels = Arc<Mutex<HashMap<JobId, broadcast::Sender<Arc<StreamMessage>>>>>;

/// The in-process notifier of a single `cp-ppo serve`: one bounded broadcast channel per
/// watched job. A slow subscriber never blocks the publisher: it lags and is told so.
pub struct LocalNotifier {
    channels: Channels,
    capacity: usize,
}

impl LocalNotifier {
    pub fn new(capacity: usize) -> LocalNotifier {
        LocalNotifier {
            channels: Arc::default(),
            capacity,
        }
    }

    /// Jobs with a channel now (for the tests of its bound).
    pub fn channel_count(&self) -> usize {
        self.channels
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .len()
    }
}

impl Notifier for LocalNotifier {
    fn publish(&self, job_id: JobId, message: StreamMessage) {
        let channels = self.channels.lock().unwrap_or_else(|e| e.into_inner());
        // No channel, or no receiver, is not an error: nobody is watching this job now.
        if let Some(sender) = channels.get(&job_id) {
            let _ = sender.send(Arc::new(message));
        }
    }

    fn subscribe(&self, job_id: JobId) -> Subscription {
        let mut channels = self.channels.lock().unwrap_or_else(|e| e.into_inner());
        let receiver = channels
            .entry(job_id)
            .or_insert_with(|| broadcast::channel(self.capacity).0)
            .subscribe();
        let channels = Arc::downgrade(&self.channels);
        Subscription {
            receiver: Some(receiver),
            release: Some(Box::new(move || {
                let Some(channels) = channels.upgrade() else {
                    return;
                };
                let mut channels = channels.lock().unwrap_or_else(|e| e.into_inner());
                if channels
                    .get(&job_id)
                    .is_some_and(|s| s.receiver_count() == 0)
                {
                    channels.remove(&job_id);
                }
            })),
        }
    }

    fn close(&self, job_id: JobId) {
        self.channels
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(&job_id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log(n: usize) -> StreamMessage {
        StreamMessage::Log {
            message: n.to_string(),
        }
    }

    #[test]
    fn a_slow_subscriber_lags_without_blocking_the_publisher_or_others() {
        let notifier = LocalNotifier::new(4);
        let mut slow = notifier.subscribe(JobId(1));
        let mut fast = notifier.subscribe(JobId(1));
        for i in 0..3 {
            notifier.publish(JobId(1), log(i));
            assert_eq!(*fast.try_recv().unwrap(), log(i));
        }
        for i in 3..10 {
            notifier.publish(JobId(1), log(i));
        }
        assert!(matches!(
            slow.try_recv(),
            Err(broadcast::error::TryRecvError::Lagged(6))
        ));
        assert_eq!(
            *slow.try_recv().unwrap(),
            log(6),
            "then the newest buffered events"
        );
    }

    #[test]
    fn close_ends_the_stream_after_buffered_events() {
        let notifier = LocalNotifier::new(4);
        let mut rx = notifier.subscribe(JobId(7));
        notifier.publish(JobId(7), log(1));
        notifier.close(JobId(7));
        assert_eq!(*rx.try_recv().unwrap(), log(1));
        assert!(matches!(
            rx.try_recv(),
            Err(broadcast::error::TryRecvError::Closed)
        ));
    }

    #[test]
    fn a_channel_lives_only_while_someone_watches() {
        let notifier = LocalNotifier::new(4);
        notifier.publish(JobId(3), log(0));
        assert_eq!(
            notifier.channel_count(),
            0,
            "publishing to nobody keeps nothing"
        );
        let first = notifier.subscribe(JobId(3));
        let mut second = notifier.subscribe(JobId(3));
        drop(first);
        notifier.publish(JobId(3), log(1));
        assert_eq!(*second.try_recv().unwrap(), log(1));
        assert_eq!(notifier.channel_count(), 1);
        drop(second);
        assert_eq!(notifier.channel_count(), 0, "the last subscriber frees it");
        // A subscriber of a job that has already ended (closed) frees what it made too.
        notifier.close(JobId(3));
        drop(notifier.subscribe(JobId(3)));
        assert_eq!(notifier.channel_count(), 0);
    }

    #[test]
    fn messages_carry_a_type_tag() {
        let json = serde_json::to_value(StreamMessage::Lagged { missed: 3 }).unwrap();
        assert_eq!(json, serde_json::json!({"type": "lagged", "missed": 3}));
    }
}
