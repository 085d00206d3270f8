//! What `/predict` keeps between requests, so that a request asks the store only when
//! something may have changed and never once per request in flight: the decoded predictors,
//! the latest checkpoint of each job, the certification of each checkpoint, and each
//! certification's quantiles.

use std::collections::HashSet;
use std::future::Future;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::AppState;
use super::error::ApiError;
use super::lookup::{ensure_env_known, find_job};
use super::predict::{CalibrationUsed, Rendered};
use crate::agent::certify::{Certification, CertifiedPolicy, CertifiedQuantiles};
use crate::agent::checkpoint::Checkpoint;
use crate::agent::inference::Predictor;
use crate::agent::mondrian::MondrianQuantiles;
use crate::agent::score::IntervalScale;
use crate::store::StoreError;
use crate::store::calibrations::CalibrationId;
use crate::store::jobs::JobId;
use crate::store::models::{ResolvedVersion, VersionSelector};

/// A certified calibration ready to serve any alpha: its scores sorted once, and each level
/// (q-hat, test coverage, Clopper-Pearson interval, median width, a Mondrian certification's
/// groups) computed and written as JSON once per alpha.
pub(super) struct Certified {
    pub(super) id: CalibrationId,
    quantiles: CertifiedQuantiles,
    levels: quick_cache::sync::Cache<u64, Arc<Rendered<CalibrationUsed>>>,
    /// A Mondrian certification's groups, each with its own scores.
    mondrian: Option<MondrianQuantiles>,
    /// What an interval's half-width is q-hat times under the served score.
    scale: IntervalScale,
}

/// Alphas whose levels a certification keeps; a client sweeping more is served, and the
/// levels asked least recently are computed again when asked.
const LEVELS_KEPT: usize = 256;

impl Certified {
    fn new(
        id: CalibrationId,
        quantiles: CertifiedQuantiles,
        mondrian: Option<MondrianQuantiles>,
        scale: IntervalScale,
    ) -> Certified {
        Certified {
            id,
            quantiles,
            levels: quick_cache::sync::Cache::new(LEVELS_KEPT),
            mondrian,
            scale,
        }
    }

    /// Whether an interval's width depends on the state beyond sigma(s) times one q-hat: its
    /// group's q-hat, or no sigma at all.
    pub(super) fn by_state(&self) -> bool {
        self.mondrian.is_some() || self.scale != IntervalScale::Sigma
    }

    /// The scale of a state's interval under the served score: its sigma, 1 for the constant
    /// score, a + b sigma for the refit one.
    pub(super) fn scale(&self, sigma: f64) -> f64 {
        self.scale.of(sigma)
    }

    pub(super) fn mondrian(&self) -> Option<&MondrianQuantiles> {
        self.mondrian.as_ref()
    }

    /// The q-hat a state of this sigma is served at `alpha`: its group's in a Mondrian
    /// certification, else the one of all states.
    pub(super) fn q_for(&self, sigma: f64, alpha: f64) -> Option<f64> {
        match &self.mondrian {
            Some(m) => m.q_hat(m.group_of(sigma), alpha),
            None => self.level(alpha).q_hat,
        }
    }

    /// The calibration scores, ascending.
    pub(super) fn scores(&self) -> &[f64] {
        self.quantiles.sorted_scores()
    }

    /// The level at `alpha`, as a response shows it.
    pub(super) fn level(&self, alpha: f64) -> Arc<Rendered<CalibrationUsed>> {
        let Ok(level) = self.levels.get_or_insert_with(&alpha.to_bits(), || {
            let level = self.quantiles.level(alpha);
            let used = CalibrationUsed::certified(level, self.id, self.mondrian.as_ref());
            Ok::<_, std::convert::Infallible>(Arc::new(Rendered::new(used)))
        });
        level
    }
}

/// What /predict keeps between requests, so that one asks the store only when something may
/// have changed, and never once per request in flight:
/// - decoded checkpoints by (job, checkpoint), as many as fit in a byte budget (a 4096-wide
///   model holds hundreds of MB, a preset's tens of KB), evicted by quick_cache's
///   S3-FIFO-like policy;
/// - which checkpoint is a job's latest, and which certification a checkpoint has, read again
///   in the background every [`LATEST_TTL`] (a running job takes a new checkpoint at each
///   evaluation, seconds apart; a certification takes seconds); only what was found is kept,
///   so that a first checkpoint or a certification serves from the moment it is stored;
/// - certifications by id, each parsed and sorted once;
/// - which version a model reference (`name`, `name@alias`, `name/3`) names, read again like
///   the latest checkpoint, so that a moved alias serves its new version within [`LATEST_TTL`].
///
/// A request that finds what it needs takes no lock beyond a shard's read lock and awaits
/// nothing (quick_cache's `get`). Concurrent misses of one key wait for one load (quick_cache's
/// placeholder: when that load finds nothing or fails, the next waiter loads, one at a time),
/// and a known key is refreshed by one task while requests go on with what it held.
pub struct PredictorCache {
    predictors: quick_cache::sync::Cache<(JobId, i64), Arc<Predictor>, PredictorBytes>,
    latest: Refreshed<JobId, i64>,
    certified_id: Refreshed<(JobId, i64, CertifiedPolicy), CalibrationId>,
    certifications: quick_cache::sync::Cache<CalibrationId, Arc<Certified>>,
    models: Refreshed<(String, VersionSelector), ResolvedVersion>,
}

/// Store lookups that go stale: each value is served as it is for [`LATEST_TTL`], then still
/// served while one background task per key reads it again, so that no request waits for the
/// store once a key is known (only the first requests of a key wait, for one read at a time).
/// A value the store no longer has is dropped by its refresh; a failed refresh keeps the old
/// one and is tried again by the next request. Keys asked least recently leave first once the
/// capacity is reached (a finished job's checkpoint is refreshed only while it is asked for).
struct Refreshed<K, V> {
    entries: Arc<quick_cache::sync::Cache<K, Timed<V>>>,
    refreshing: Arc<Mutex<HashSet<K>>>,
}

#[derive(Clone)]
struct Timed<V> {
    value: V,
    read: Instant,
}

impl<K, V> Refreshed<K, V>
where
    K: std::hash::Hash + Eq + Clone + Send + Sync + 'static,
    V: Clone + Send + Sync + 'static,
{
    fn new(capacity: usize) -> Refreshed<K, V> {
        Refreshed {
            entries: Arc::new(quick_cache::sync::Cache::new(capacity)),
            refreshing: Arc::default(),
        }
    }

    /// `key`'s value, read with `load` when it is not held (None when the store has none).
    /// `load` runs only on a miss or a refresh, so a hit clones nothing of the store's (its
    /// pool's counts are shared by every thread).
    async fn get<L, F>(&self, key: K, load: L) -> Result<Option<V>, ApiError>
    where
        L: FnOnce() -> F,
        F: Future<Output = Result<Option<V>, StoreError>> + Send + 'static,
    {
        if let Some(held) = self.entries.get(&key) {
            if held.read.elapsed() >= LATEST_TTL && self.start_refresh(&key) {
                let (entries, refreshing, read) =
                    (self.entries.clone(), self.refreshing.clone(), load());
                tokio::spawn(async move {
                    match read.await {
                        Ok(Some(value)) => {
                            let read = Instant::now();
                            entries.insert(key.clone(), Timed { value, read })
                        }
                        Ok(None) => {
                            entries.remove(&key);
                        }
                        Err(e) => tracing::warn!("refreshing a /predict lookup: {e}"),
                    }
                    lock(&refreshing).remove(&key);
                });
            }
            return Ok(Some(held.value));
        }
        let read = load();
        let timed = found(&self.entries, &key, async move {
            let value = read.await?;
            Ok(value.map(|value| Timed {
                value,
                read: Instant::now(),
            }))
        })
        .await?;
        Ok(timed.map(|t| t.value))
    }

    /// Whether this caller is the one to refresh `key` (none is in flight).
    fn start_refresh(&self, key: &K) -> bool {
        lock(&self.refreshing).insert(key.clone())
    }
}

fn lock<T>(mutex: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    mutex.lock().unwrap_or_else(|e| e.into_inner())
}

/// A predictor's weight in the cache: its bytes.
#[derive(Clone)]
struct PredictorBytes;

impl quick_cache::Weighter<(JobId, i64), Arc<Predictor>> for PredictorBytes {
    fn weight(&self, _key: &(JobId, i64), predictor: &Arc<Predictor>) -> u64 {
        predictor.memory_bytes().max(1)
    }
}

/// How long "the latest checkpoint of job j is n" and "checkpoint n has certification c" are
/// served before they are read again (in the background: see [`Refreshed`]).
const LATEST_TTL: Duration = Duration::from_millis(250);

impl PredictorCache {
    /// A cache of at most `max_bytes` of predictors, and `capacity` certifications (each holds
    /// every drawn state of its certification).
    pub fn new(max_bytes: u64, capacity: usize) -> PredictorCache {
        let keys = capacity * 64;
        PredictorCache {
            predictors: quick_cache::sync::Cache::with_weighter(
                capacity,
                max_bytes,
                PredictorBytes,
            ),
            latest: Refreshed::new(keys),
            certified_id: Refreshed::new(keys),
            certifications: quick_cache::sync::Cache::new(capacity),
            models: Refreshed::new(keys),
        }
    }

    /// Bytes of the predictors held now.
    pub fn bytes(&self) -> u64 {
        self.predictors.weight()
    }
}

/// Why a load put nothing in its cache.
enum NotKept {
    /// The store has none (yet): asked again next time.
    Absent,
    Failed(StoreError),
}

/// `key`'s value from `cache`, or from `load` (one load at a time for the requests that miss
/// it at once); a value the store does not have is not kept.
async fn found<K, V>(
    cache: &quick_cache::sync::Cache<K, V>,
    key: &K,
    load: impl Future<Output = Result<Option<V>, StoreError>>,
) -> Result<Option<V>, ApiError>
where
    K: std::hash::Hash + Eq + Clone,
    V: Clone,
{
    let loaded = cache
        .get_or_insert_async(key, async {
            match load.await {
                Ok(Some(value)) => Ok(value),
                Ok(None) => Err(NotKept::Absent),
                Err(e) => Err(NotKept::Failed(e)),
            }
        })
        .await;
    match loaded {
        Ok(value) => Ok(Some(value)),
        Err(NotKept::Absent) => Ok(None),
        Err(NotKept::Failed(e)) => Err(e.into()),
    }
}

/// The latest checkpoint of a job, if it has one.
pub(super) async fn latest_checkpoint(
    state: &AppState,
    job_id: JobId,
) -> Result<Option<i64>, ApiError> {
    (state.predictors.latest)
        .get(job_id, || {
            let store = state.store.clone();
            async move { store.latest_checkpoint_n(job_id).await }
        })
        .await
}

/// The version that a model reference names, if the model and the version exist.
pub(super) async fn model_version(
    state: &AppState,
    name: String,
    selector: VersionSelector,
) -> Result<Option<ResolvedVersion>, ApiError> {
    let key = (name.clone(), selector.clone());
    (state.predictors.models)
        .get(key, || {
            let store = state.store.clone();
            async move { store.resolve_version(&name, &selector).await }
        })
        .await
}

/// The newest certified calibration of checkpoint `n` of a job for `policy`, if any.
pub(super) async fn certified(
    state: &AppState,
    job_id: JobId,
    n: i64,
    policy: CertifiedPolicy,
) -> Result<Option<Arc<Certified>>, ApiError> {
    let id = (state.predictors.certified_id)
        .get((job_id, n, policy), || {
            let store = state.store.clone();
            async move { store.certified_calibration_id(job_id, n, policy).await }
        })
        .await?;
    let Some(id) = id else {
        return Ok(None);
    };
    certification(state, id)
        .await?
        .map(Some)
        .ok_or_else(|| ApiError::Internal(format!("calibration {id} vanished")))
}

/// The certified calibration `id`, parsed and sorted once; None when the store has no
/// succeeded calibration of that id (any more).
pub(super) async fn certification(
    state: &AppState,
    id: CalibrationId,
) -> Result<Option<Arc<Certified>>, ApiError> {
    found(&state.predictors.certifications, &id, async {
        let Some(text) = state.store.certification_json(id).await? else {
            return Ok(None);
        };
        // Up to 200,000 drawn states to parse and sort: off the async threads.
        let (quantiles, mondrian, scale) = tokio::task::spawn_blocking(move || {
            serde_json::from_str::<Certification>(&text).map(|c| {
                let served = c.served();
                let certification = &served.certification;
                let mondrian = c
                    .options
                    .groups
                    .map(|g| MondrianQuantiles::of(certification, g));
                (certification.quantiles(), mondrian, served.scale)
            })
        })
        .await
        .map_err(|e| StoreError::Corrupt(e.to_string()))?
        .map_err(|e| StoreError::Corrupt(format!("calibration {id}: {e}")))?;
        Ok(Some(Arc::new(Certified::new(
            id, quantiles, mondrian, scale,
        ))))
    })
    .await
}

/// The predictor of checkpoint `n` of a job, decoded once whatever the requests in flight.
pub(super) async fn predictor(
    state: &AppState,
    id: JobId,
    n: i64,
) -> Result<Arc<Predictor>, ApiError> {
    state
        .predictors
        .predictors
        .get_or_insert_async(&(id, n), async {
            let Some(bytes) = state.store.checkpoint_data(id, n).await? else {
                find_job(state, id).await?;
                return Err(ApiError::NotFound(format!(
                    "job {id} has no checkpoint {n}"
                )));
            };
            let unreadable =
                move |e| ApiError::Internal(format!("checkpoint {n} of job {id}: {e}"));
            let checkpoint = tokio::task::spawn_blocking(move || Checkpoint::from_bytes(&bytes))
                .await
                .map_err(|e| ApiError::Internal(e.to_string()))?
                .map_err(unreadable)?;
            // A remote env's spaces shape the networks: this process may not know it yet.
            ensure_env_known(state, &checkpoint.config().env).await?;
            let predictor =
                tokio::task::spawn_blocking(move || Predictor::from_checkpoint(&checkpoint))
                    .await
                    .map_err(|e| ApiError::Internal(e.to_string()))?
                    .map_err(unreadable)?;
            // A predictor heavier than the whole budget is served but not kept.
            Ok(Arc::new(predictor))
        })
        .await
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::config::ConfigOverrides;
    use crate::agent::trainer::Trainer;

    fn predictor(hidden_dim: usize) -> Arc<Predictor> {
        let config = ConfigOverrides {
            env: Some("CartPole-v1".into()),
            hidden_dim: Some(hidden_dim),
            ..Default::default()
        }
        .resolve()
        .unwrap();
        let checkpoint = Trainer::new(config).unwrap().checkpoint().unwrap();
        Arc::new(Predictor::from_checkpoint(&checkpoint).unwrap())
    }

    /// A stale value is served at once while one read refreshes it, however many requests
    /// see it stale; a value the store lost is dropped by its refresh.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_stale_lookup_is_served_while_one_read_refreshes_it() {
        use std::sync::atomic::{AtomicU64, Ordering};
        let cache: Refreshed<u8, u64> = Refreshed::new(16);
        let reads = Arc::new(AtomicU64::new(0));
        let gone = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let get = || {
            let (reads, gone) = (reads.clone(), gone.clone());
            cache.get(1, move || async move {
                let n = reads.fetch_add(1, Ordering::SeqCst) + 1;
                // A slow store: every request in the window sees the old value.
                tokio::time::sleep(Duration::from_millis(100)).await;
                Ok((!gone.load(Ordering::SeqCst)).then_some(n))
            })
        };
        assert_eq!(get().await.unwrap(), Some(1));
        tokio::time::sleep(LATEST_TTL).await;
        let started = Instant::now();
        for _ in 0..20 {
            assert_eq!(get().await.unwrap(), Some(1), "the held value, not a wait");
        }
        assert!(
            started.elapsed() < Duration::from_millis(100),
            "no request waited"
        );
        wait_until(|| reads.load(Ordering::SeqCst) == 2).await;
        wait_until(|| lock(&cache.refreshing).is_empty()).await;
        assert_eq!(
            get().await.unwrap(),
            Some(2),
            "refreshed once, for everybody"
        );
        gone.store(true, Ordering::SeqCst);
        tokio::time::sleep(LATEST_TTL).await;
        assert_eq!(get().await.unwrap(), Some(2));
        wait_until(|| lock(&cache.refreshing).is_empty()).await;
        assert_eq!(
            get().await.unwrap(),
            None,
            "dropped, then read again: the store has none"
        );
        assert_eq!(reads.load(Ordering::SeqCst), 4);
    }

    async fn wait_until(condition: impl Fn() -> bool) {
        let deadline = Instant::now() + Duration::from_secs(10);
        while !condition() {
            assert!(Instant::now() < deadline, "never happened");
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    }

    #[test]
    fn the_cache_holds_predictors_up_to_its_bytes() {
        let small = predictor(64);
        let big = predictor(512);
        let budget = 3 * small.memory_bytes();
        assert!(big.memory_bytes() > budget);
        let cache = PredictorCache::new(budget, 16);
        for n in 0..10 {
            cache.predictors.insert((JobId(1), n), small.clone());
            assert!(cache.bytes() <= budget, "{} > {budget}", cache.bytes());
        }
        assert!(cache.predictors.len() <= 3);
        // One heavier than the whole budget is not kept.
        cache.predictors.insert((JobId(2), 1), big);
        assert!(cache.predictors.get(&(JobId(2), 1)).is_none());
        assert!(cache.bytes() <= budget);
    }
}
