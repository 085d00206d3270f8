//! The HTTP service: axum routes per resource, RFC 7807 errors, bearer-token auth, OpenAPI.

pub mod auth;
pub mod calibrations;
pub mod dashboard;
pub mod envs;
pub mod error;
pub mod feedback;
pub mod jobs;
mod lookup;
pub mod models;
pub mod origin;
pub mod predict;
pub mod predictor_cache;
pub mod socket;
pub mod stream;
pub mod sweeps;

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use tower::ServiceBuilder;
use tower_http::trace::{DefaultOnResponse, TraceLayer};
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_swagger_ui::SwaggerUi;

use crate::agent::budget::Limits;
use crate::env::remote::AddressPolicy;
use crate::events::{LocalNotifier, Notifier};
use crate::store::{Store, StoreOptions};
use crate::worker::{JobControl, WorkerContext, WorkerPool};
use auth::BearerScheme;

/// Limits and options of one service process.
#[derive(Debug, Clone)]
pub struct ServiceConfig {
    /// When set, every route but `/health` needs `Authorization: Bearer <token>`.
    pub api_token: Option<String>,
    /// `POST /jobs` answers 429 once this many jobs are queued.
    pub max_queued: i64,
    /// Most states in one `POST /predict`.
    pub max_predict_states: usize,
    /// Most multiply-adds (states x the model's parameters) one `POST /predict` may ask for.
    pub max_predict_work: u64,
    /// Largest request body, in bytes.
    pub max_body_bytes: usize,
    /// Time limit of a request (the WebSocket stream excepted).
    pub request_timeout: Duration,
    /// What one job may ask of the machine; beyond it `POST /jobs` answers 422.
    pub limits: Limits,
    /// A job (or calibration) whose process died under it this many times ends failed instead
    /// of being requeued again.
    pub max_attempts: u32,
    /// Web origins besides the server's own whose pages may change state or open a stream
    /// (`https://host:port`, as a browser sends it).
    pub allowed_origins: Vec<String>,
    /// Host names besides the loopback's that a loopback-bound server answers.
    pub allowed_hosts: Vec<String>,
    /// Only loopback Host names are answered (see [`origin`]); [`Server::start`] sets it from
    /// the address it binds.
    pub loopback_only: bool,
    /// Caps and timeouts of the WebSocket streams.
    pub stream_limits: socket::StreamLimits,
    /// Bytes of decoded checkpoints `/predict` keeps loaded.
    pub predictor_cache_bytes: u64,
    /// Checkpoint retention and the database's size limit.
    pub store: StoreOptions,
    /// How long a shutdown waits for running jobs to reach a rollout boundary and checkpoint
    /// there; after it, they stop within a step and resume from their latest stored
    /// checkpoint.
    pub shutdown_grace: Duration,
    /// The networks a registered env server may be on (loopback unless the operator allows
    /// more): registration and the workers connect nowhere else.
    pub env_hosts: AddressPolicy,
}

impl Default for ServiceConfig {
    fn default() -> Self {
        ServiceConfig {
            api_token: None,
            max_queued: 1000,
            max_predict_states: 1024,
            // A few seconds of one core: 1024 states of a 1M-parameter model.
            max_predict_work: 1 << 30,
            max_body_bytes: 1 << 20,
            request_timeout: Duration::from_secs(30),
            limits: Limits::default(),
            max_attempts: 3,
            allowed_origins: Vec::new(),
            allowed_hosts: Vec::new(),
            loopback_only: false,
            stream_limits: socket::StreamLimits::default(),
            predictor_cache_bytes: 512 << 20,
            store: StoreOptions::default(),
            // Docker's stop waits 10 s before SIGKILL: checkpoint well inside it.
            shutdown_grace: Duration::from_secs(5),
            env_hosts: AddressPolicy::default(),
        }
    }
}

/// What every handler shares, behind one `Arc`: each request clones it several times (the
/// middleware's and the handler's extractors), and one reference count bounces between the
/// cores where one per field did.
#[derive(Clone)]
pub struct AppState(Arc<Shared>);

impl std::ops::Deref for AppState {
    type Target = Shared;

    fn deref(&self) -> &Shared {
        &self.0
    }
}

/// The fields of [`AppState`].
pub struct Shared {
    pub store: Store,
    pub notifier: Arc<dyn Notifier>,
    pub control: Arc<JobControl>,
    pub predictors: Arc<predictor_cache::PredictorCache>,
    pub streams: Arc<socket::StreamSlots>,
    pub config: Arc<ServiceConfig>,
}

#[derive(OpenApi)]
#[openapi(
    info(
        title = "cp-ppo",
        description = "Training as a service for Conformalized PPO: post training jobs, watch reward, \
                       coverage and q-hat live, and get calibrated value intervals for states."
    ),
    components(schemas(error::Problem, crate::events::StreamMessage)),
    modifiers(&BearerScheme),
    // Either: a server runs with a token (--api-token, or generated on a non-loopback
    // address) or without one (loopback, --insecure-no-token), and the document serves both.
    security((), ("bearer" = [])),
    tags(
        (name = "jobs", description = "Training jobs, their metrics and checkpoints"),
        (name = "predict", description = "Calibrated value intervals from a trained job or a named model"),
        (name = "models", description = "Named models: versions that pin a job's checkpoint, and aliases that point at a version"),
        (name = "envs", description = "Built-in environments and the remote ones users register"),
        (name = "sweeps", description = "Configurations x seeds of one job body, their aggregates over seeds and paired comparisons"),
        (name = "meta", description = "Health"),
    )
)]
pub struct ApiDoc;

/// The routes with a request timeout, the long-lived stream route, and the OpenAPI document
/// of both.
fn routes() -> (Router<AppState>, Router<AppState>, utoipa::openapi::OpenApi) {
    let (timed, mut openapi) = OpenApiRouter::with_openapi(ApiDoc::openapi())
        .merge(jobs::router())
        .merge(calibrations::router())
        .merge(predict::router())
        .merge(feedback::router())
        .merge(envs::router())
        .merge(sweeps::router())
        .merge(models::router())
        .merge(dashboard::router())
        .split_for_parts();
    let (stream, stream_doc) = stream::router()
        .merge(sweeps::stream_router())
        .merge(models::stream_router())
        .split_for_parts();
    openapi.merge(stream_doc);
    state_config_ranges(&mut openapi);
    (timed, stream, openapi)
}

/// Writes every numeric config field's allowed range (`agent::config::field_ranges`, what
/// validation enforces) into the schemas of the config a job is posted with and shows, so
/// that generated clients and schema-driven testers know what the API accepts.
fn state_config_ranges(openapi: &mut utoipa::openapi::OpenApi) {
    use utoipa::Number;
    use utoipa::openapi::schema::{SchemaType, Type};
    use utoipa::openapi::{RefOr, Schema};
    let Some(components) = openapi.components.as_mut() else {
        return;
    };
    // Integer fields' bounds as integers, real fields' as reals.
    let number = |value: f64, integer: bool| {
        if integer {
            Number::UInt(value as usize)
        } else {
            Number::Float(value)
        }
    };
    for name in ["ConfigOverrides", "TrainConfig"] {
        let Some(RefOr::T(Schema::Object(config))) = components.schemas.get_mut(name) else {
            continue;
        };
        for range in crate::agent::config::field_ranges() {
            let Some(RefOr::T(Schema::Object(field))) = config.properties.get_mut(range.field)
            else {
                continue;
            };
            let integer = match &field.schema_type {
                SchemaType::Type(t) => *t == Type::Integer,
                SchemaType::Array(types) => types.contains(&Type::Integer),
                SchemaType::AnyValue => false,
            };
            let low = number(range.low, integer);
            (field.minimum, field.exclusive_minimum) = if range.low_in {
                (Some(low), None)
            } else {
                (None, Some(low))
            };
            let high = range.high.map(|high| number(high, integer));
            (field.maximum, field.exclusive_maximum) = if range.high_in {
                (high, None)
            } else {
                (None, high)
            };
        }
    }
}

/// The OpenAPI document of the service (what `cp-ppo openapi` prints).
pub fn openapi() -> utoipa::openapi::OpenApi {
    routes().2
}

/// The token a server bound to `addr` runs with: the given one; on a non-loopback address
/// without one, a generated one (as Jupyter does), unless `insecure_no_token` says the
/// network in front of it does the guarding. The caller prints a generated token.
pub fn token_for(addr: SocketAddr, given: Option<String>, insecure_no_token: bool) -> TokenChoice {
    match given {
        Some(token) => TokenChoice::Given(token),
        None if addr.ip().is_loopback() || insecure_no_token => TokenChoice::None,
        None => {
            use rand::Rng;
            let bytes: [u8; 24] = rand::rng().random();
            TokenChoice::Generated(bytes.iter().map(|b| format!("{b:02x}")).collect())
        }
    }
}

/// What [`token_for`] decided.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TokenChoice {
    Given(String),
    Generated(String),
    /// No token: a loopback server, or an explicit opt-out.
    None,
}

impl TokenChoice {
    pub fn token(&self) -> Option<String> {
        match self {
            TokenChoice::Given(t) | TokenChoice::Generated(t) => Some(t.clone()),
            TokenChoice::None => None,
        }
    }
}

/// The application: routes, docs, auth, limits.
pub fn app(state: AppState) -> Router {
    let (timed, stream, openapi) = routes();
    let timeout =
        axum::middleware::from_fn_with_state(state.config.request_timeout, error::time_limit);
    // An unknown route's 404 passes the time limit too: /predict's bench takes it as the
    // floor of a request through the same middleware.
    Router::new()
        .merge(timed.fallback(error::no_route).layer(timeout))
        .merge(stream)
        .merge(SwaggerUi::new("/docs").url("/openapi.json", openapi))
        .method_not_allowed_fallback(error::wrong_method)
        // Outermost first: every request is logged, then sized, then its origin and its token
        // are checked.
        .layer(
            ServiceBuilder::new()
                .layer(request_log())
                .layer(DefaultBodyLimit::max(state.config.max_body_bytes))
                .layer(axum::middleware::from_fn_with_state(
                    state.clone(),
                    origin::guard,
                ))
                .layer(axum::middleware::from_fn_with_state(
                    state.clone(),
                    auth::require_token,
                )),
        )
        .with_state(state)
}

/// One log line per request: method, path, status and latency. The path without the query,
/// which may carry the API token (`?token=` of the stream and the dashboard).
fn request_log() -> TraceLayer<
    tower_http::classify::SharedClassifier<tower_http::classify::ServerErrorsAsFailures>,
    impl Fn(&axum::http::Request<axum::body::Body>) -> tracing::Span + Clone,
> {
    TraceLayer::new_for_http()
        .make_span_with(|request: &axum::http::Request<axum::body::Body>| {
            tracing::info_span!("request", method = %request.method(), path = %request.uri().path())
        })
        .on_response(DefaultOnResponse::new().level(tracing::Level::INFO))
}

/// A running service: the bound address and the means to stop it.
pub struct Server {
    pub addr: SocketAddr,
    shutdown_grace: Duration,
    shutdown: tokio::sync::watch::Sender<bool>,
    task: tokio::task::JoinHandle<std::io::Result<()>>,
    workers: WorkerPool,
}

impl Server {
    /// Opens the store, starts `workers` worker threads (and the reaper that requeues work a
    /// dead process left running once its lease ends) and serves on `addr` (port 0: any free
    /// port).
    pub async fn start(
        addr: SocketAddr,
        database: &str,
        workers: usize,
        mut config: ServiceConfig,
    ) -> Result<Server, Box<dyn std::error::Error + Send + Sync>> {
        config.loopback_only = addr.ip().is_loopback();
        let state_grace = config.shutdown_grace;
        let store = Store::connect_with(database, config.store).await?;
        store.catalog_all_envs(&config.env_hosts).await?;
        let notifier: Arc<dyn Notifier> = Arc::new(LocalNotifier::new(1024));
        let control = Arc::new(JobControl::default());
        let pool = WorkerPool::start(
            workers,
            WorkerContext {
                process: crate::worker::process_name(),
                store: store.clone(),
                notifier: notifier.clone(),
                runtime: tokio::runtime::Handle::current(),
                control: control.clone(),
                limits: config.limits,
                max_attempts: config.max_attempts,
                env_hosts: config.env_hosts.clone(),
            },
        )?;
        let state = AppState(Arc::new(Shared {
            store,
            notifier,
            control: control.clone(),
            predictors: Arc::new(predictor_cache::PredictorCache::new(
                config.predictor_cache_bytes,
                16,
            )),
            streams: Arc::default(),
            config: Arc::new(config),
        }));
        let listener = tokio::net::TcpListener::bind(addr).await?;
        let addr = listener.local_addr()?;
        let (shutdown, mut stopped) = tokio::sync::watch::channel(false);
        let app = app(state);
        let task = tokio::spawn(async move {
            axum::serve(listener, app)
                .with_graceful_shutdown(async move {
                    let _ = stopped.wait_for(|s| *s).await;
                })
                .await
        });
        Ok(Server {
            addr,
            shutdown_grace: state_grace,
            shutdown,
            task,
            workers: pool,
        })
    }

    /// Graceful stop: running jobs are checkpointed at their next rollout boundary and
    /// requeued, then the server closes. Past the shutdown grace, jobs still in an update stop
    /// within a step and resume from their latest stored checkpoint: the stop takes at most the
    /// grace plus about a second.
    pub async fn stop(self) {
        self.workers.stop(self.shutdown_grace).await;
        let _ = self.shutdown.send(true);
        let _ = self.task.await;
    }
}
