//! `cp-ppo serve`: the training service (REST API, WebSocket stream, worker pool, store).

use clap::Args;

use cp_ppo::service::{Server, ServiceConfig, TokenChoice, token_for};

use super::worker::WorkArgs;
use super::{CliResult, init_log, shutdown_signal};

#[derive(Args)]
pub(super) struct ServeArgs {
    /// Address to listen on.
    #[arg(long, env = "CP_PPO_ADDR", default_value = "127.0.0.1:8080")]
    addr: std::net::SocketAddr,
    #[command(flatten)]
    work: WorkArgs,
    /// Require `Authorization: Bearer <token>` on every route but /health. On an address other
    /// than the loopback, one is generated and printed when none is given.
    #[arg(long, env = "CP_PPO_API_TOKEN", hide_env_values = true)]
    api_token: Option<String>,
    /// Serve a non-loopback address without a token (a proxy in front does the guarding).
    #[arg(long, env = "CP_PPO_INSECURE_NO_TOKEN", conflicts_with = "api_token")]
    insecure_no_token: bool,
    /// A web origin whose pages may change state or open streams, besides the server's own
    /// (e.g. https://lab.example:3000); repeat for more.
    #[arg(long, env = "CP_PPO_ALLOWED_ORIGINS", value_delimiter = ',')]
    allowed_origin: Vec<String>,
    /// A Host name a loopback-bound server answers besides the loopback's; repeat for more.
    #[arg(long, env = "CP_PPO_ALLOWED_HOSTS", value_delimiter = ',')]
    allowed_host: Vec<String>,
    /// Refuse new jobs (429) once this many are queued.
    #[arg(long, env = "CP_PPO_MAX_QUEUED", default_value_t = 1000)]
    max_queued: i64,
    /// Multiply-adds (states x the model's parameters) one POST /predict may ask for.
    #[arg(long, env = "CP_PPO_MAX_PREDICT_WORK", default_value_t = ServiceConfig::default().max_predict_work)]
    max_predict_work: u64,
    /// Bytes of decoded checkpoints POST /predict keeps loaded.
    #[arg(long, env = "CP_PPO_PREDICTOR_CACHE_BYTES", default_value_t = ServiceConfig::default().predictor_cache_bytes)]
    predictor_cache_bytes: u64,
}

pub(super) fn serve(args: ServeArgs) -> CliResult {
    init_log();
    let work = &args.work;
    let workers = work.workers();
    let token = token_for(args.addr, args.api_token, args.insecure_no_token);
    if let TokenChoice::Generated(token) = &token {
        // On stderr, where a container's log and a terminal show it, and once.
        eprintln!(
            "cp-ppo: {} is not a loopback address and no --api-token was given, so this token \
             was generated; send it as `Authorization: Bearer {token}`, open the dashboard at \
             http://{}/?token={token}, or pass --api-token (or --insecure-no-token)",
            args.addr, args.addr
        );
    }
    let config = ServiceConfig {
        api_token: token.token(),
        allowed_origins: args.allowed_origin,
        allowed_hosts: args.allowed_host,
        max_queued: args.max_queued,
        limits: work.limits(),
        max_attempts: work.max_attempts,
        max_predict_work: args.max_predict_work,
        predictor_cache_bytes: args.predictor_cache_bytes,
        store: work.store()?,
        shutdown_grace: work.shutdown_grace()?,
        env_hosts: work.env_hosts()?,
        ..Default::default()
    };
    let runtime = tokio::runtime::Runtime::new().map_err(|e| e.to_string())?;
    runtime.block_on(async {
        let server = Server::start(args.addr, &work.database, workers, config)
            .await
            .map_err(|e| format!("cannot start the service: {e}"))?;
        tracing::info!(
            "cp-ppo serving on http://{} with {workers} worker(s), database {}",
            server.addr,
            work.database
        );
        shutdown_signal().await;
        tracing::info!("shutting down: checkpointing running jobs");
        server.stop().await;
        Ok(())
    })
}
