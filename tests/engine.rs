//! The engine as a whole: determinism, exact resume, checkpoints, and learning.
//! Run with `--release`: these tests train real (short) runs.

use std::sync::Arc;

use cp_ppo::agent::checkpoint::Checkpoint;
use cp_ppo::agent::config::{Algorithm, BackendKind, Calibration, ConfigOverrides, TrainConfig};
use cp_ppo::agent::conformal::CalibrationSet;
use cp_ppo::agent::error::TrainError;
use cp_ppo::agent::eval::Evaluation;
use cp_ppo::agent::stop::StopSignal;
use cp_ppo::agent::trainer::{MetricPoint, Observer, Outcome, Trainer};

/// A short CartPole or Pendulum run: small rollouts so that a test takes about a second.
fn short_config(env: &str, algorithm: Algorithm, seed: u64, backend: BackendKind) -> TrainConfig {
    ConfigOverrides {
        env: Some(env.into()),
        algorithm: Some(algorithm),
        seed: Some(seed),
        total_steps: Some(3 * 512),
        n_steps: Some(512 / TrainConfig::preset(env, algorithm).unwrap().n_envs),
        n_epochs: Some(2),
        n_min: Some(50),
        n_update: Some(2),
        n_evaluations: Some(3),
        eval_episodes: Some(2),
        backend: Some(backend),
        ..Default::default()
    }
    .resolve()
    .unwrap()
}

/// Records metrics and checkpoints; pauses the run after `pause_after` metric points.
#[derive(Default)]
struct Recorder {
    points: Vec<MetricPoint>,
    checkpoints: Vec<Checkpoint>,
    pause_after: Option<(usize, Arc<StopSignal>)>,
}

impl Observer for Recorder {
    fn metric(&mut self, point: &MetricPoint) {
        self.points.push(point.clone());
        if let Some((n, stop)) = &self.pause_after
            && self.points.len() == *n
        {
            stop.pause();
        }
    }
    fn checkpoint(&mut self, checkpoint: &Checkpoint, _evaluation: &Evaluation) {
        self.checkpoints.push(checkpoint.clone());
    }
}

/// Metric histories without the wall-clock field, which no two runs share.
fn without_timing(points: &[MetricPoint]) -> Vec<MetricPoint> {
    points
        .iter()
        .map(|p| MetricPoint {
            steps_per_second: 0.0,
            ..p.clone()
        })
        .collect()
}

fn run(config: TrainConfig) -> (Recorder, Outcome) {
    let mut recorder = Recorder::default();
    let outcome = Trainer::new(config)
        .unwrap()
        .run(&mut recorder, &StopSignal::default())
        .unwrap();
    (recorder, outcome)
}

fn backends() -> Vec<BackendKind> {
    let mut b = vec![BackendKind::Flex];
    if cfg!(feature = "ndarray") {
        b.push(BackendKind::Ndarray);
    }
    b
}

#[test]
fn same_seed_gives_identical_metric_histories_on_every_backend() {
    for backend in backends() {
        for (env, algo) in [
            ("CartPole-v1", Algorithm::CpPpo),
            ("Pendulum-v1", Algorithm::CpPpo),
            ("Acrobot-v1", Algorithm::Ppo),
        ] {
            let (a, _) = run(short_config(env, algo, 3, backend));
            let (b, _) = run(short_config(env, algo, 3, backend));
            assert_eq!(a.points.len(), 3, "{env} {backend:?}: one point per update");
            assert_eq!(
                without_timing(&a.points),
                without_timing(&b.points),
                "{env} {backend:?}"
            );
            let (c, _) = run(short_config(env, algo, 4, backend));
            assert_ne!(
                without_timing(&a.points),
                without_timing(&c.points),
                "{env}: the seed matters"
            );
        }
    }
}

#[test]
fn cp_ppo_reports_all_coverage_numbers_and_ppo_reports_none() {
    let (cp, outcome) = run(short_config(
        "CartPole-v1",
        Algorithm::CpPpo,
        0,
        BackendKind::Flex,
    ));
    let last = cp.points.last().unwrap();
    for (name, value) in [
        ("q_hat", last.q_hat),
        ("coverage_online", last.coverage_online),
        (
            "coverage_online_cumulative",
            last.coverage_online_cumulative,
        ),
        ("coverage_window", last.coverage_window),
        ("coverage_eval", last.coverage_eval),
        ("interval_width", last.interval_width),
    ] {
        let v = value.unwrap_or_else(|| panic!("{name} missing"));
        assert!(v.is_finite() && v >= 0.0, "{name} = {v}");
    }
    assert!(
        last.coverage_window.unwrap() >= 0.9 - 1e-9,
        "in-sample coverage >= 1 - alpha"
    );
    let Outcome::Finished(result) = outcome else {
        panic!("not finished")
    };
    assert_eq!(result.coverage_online, last.coverage_online_cumulative);
    assert!(result.final_reward.is_finite());

    let (ppo, _) = run(short_config(
        "CartPole-v1",
        Algorithm::Ppo,
        0,
        BackendKind::Flex,
    ));
    let last = ppo.points.last().unwrap();
    assert!(
        last.q_hat.is_none() && last.coverage_online.is_none() && last.uncertainty_loss.is_none()
    );
}

/// `compare_calibrations` only watches: the metric history is the run's without it, the summary
/// carries every method and set once, the run's own first and equal to its own numbers, and the
/// watchers survive a checkpoint.
#[test]
fn compared_calibrations_watch_the_same_stream_without_changing_the_run() {
    let config = TrainConfig {
        calibration: Calibration::QuantileTracking,
        ..short_config("CartPole-v1", Algorithm::CpPpo, 5, BackendKind::Flex)
    };
    let (alone, alone_outcome) = run(config.clone());
    let watching = TrainConfig {
        compare_calibrations: true,
        ..config
    };
    let (watched, outcome) = run(watching.clone());
    assert_eq!(
        without_timing(&alone.points),
        without_timing(&watched.points)
    );
    let (Outcome::Finished(alone), Outcome::Finished(result)) = (alone_outcome, outcome) else {
        panic!("not finished")
    };
    assert!(alone.calibrations.is_empty());
    let methods: std::collections::HashSet<_> = result
        .calibrations
        .iter()
        .map(|c| (c.calibration, c.calibration_set))
        .collect();
    let every = Calibration::ALL.len() * CalibrationSet::ALL.len();
    assert_eq!((result.calibrations.len(), methods.len()), (every, every));
    let own = &result.calibrations[0];
    assert_eq!(
        (own.calibration, own.calibration_set),
        (Calibration::QuantileTracking, CalibrationSet::Fifo)
    );
    assert_eq!(own.online.coverage, result.coverage_online);
    assert_eq!(own.online.coverage_median, result.coverage_online_median);
    for c in &result.calibrations {
        assert!(
            c.online.rollouts > 0,
            "{c:?}: the short run has calibrated rollouts"
        );
    }
    let window = result
        .calibrations
        .iter()
        .find(|c| c.calibration == Calibration::Window)
        .unwrap();
    assert_ne!(window.online, own.online, "another method, another record");

    let (_, _, outcome) = run_with_a_restart(watching);
    let Outcome::Finished(again) = outcome else {
        panic!("not finished")
    };
    assert_eq!(again.calibrations, result.calibrations);
}

/// Runs `config`, pausing after the first update and resuming from the checkpoint's bytes, as a
/// server restart would: the two halves' recorders and the outcome.
fn run_with_a_restart(config: TrainConfig) -> (Recorder, Recorder, Outcome) {
    let stop = Arc::new(StopSignal::default());
    let mut first = Recorder {
        pause_after: Some((1, stop.clone())),
        ..Default::default()
    };
    let mut trainer = Trainer::new(config).unwrap();
    assert_eq!(trainer.run(&mut first, &stop).unwrap(), Outcome::Stopped);
    assert_eq!(trainer.progress().updates, 1);
    let bytes = trainer.checkpoint().unwrap().to_bytes();
    drop(trainer);
    let mut resumed = Trainer::resume(&Checkpoint::from_bytes(&bytes).unwrap()).unwrap();
    let mut second = Recorder::default();
    let outcome = resumed.run(&mut second, &StopSignal::default()).unwrap();
    (first, second, outcome)
}

#[test]
fn evaluations_follow_the_protocol_and_carry_checkpoints() {
    let (rec, outcome) = run(short_config(
        "Pendulum-v1",
        Algorithm::CpPpo,
        1,
        BackendKind::Flex,
    ));
    // 3 updates of 512 steps with an eval every 512 steps: every update evaluates.
    let evals: Vec<_> = rec
        .points
        .iter()
        .filter(|p| p.eval_reward_mean.is_some())
        .collect();
    assert_eq!(evals.len(), 3);
    assert_eq!(rec.checkpoints.len(), 3);
    assert_eq!(rec.checkpoints.last().unwrap().step, 1536);
    let Outcome::Finished(result) = outcome else {
        panic!()
    };
    assert_eq!(
        Some(result.final_reward),
        evals.last().unwrap().eval_reward_mean
    );
    assert!(result.final_reward < 0.0, "Pendulum returns are costs");
}

#[test]
fn a_paused_run_resumes_exactly_where_it_stopped() {
    // A Box2D env too (continuous, with wind), whose snapshot replays its episodes.
    let mut lander = short_config("LunarLander-v3", Algorithm::CpPpo, 11, BackendKind::Flex);
    lander.env_options = serde_json::json!({"continuous": true, "enable_wind": true})
        .as_object()
        .cloned()
        .unwrap();
    lander.validate().unwrap();
    for config in [
        short_config("Pendulum-v1", Algorithm::CpPpo, 11, BackendKind::Flex),
        short_config("CartPole-v1", Algorithm::CpPpo, 11, BackendKind::Flex),
        lander,
    ] {
        let env = config.env.clone();
        let (whole, _) = run(config.clone());
        let (first, second, outcome) = run_with_a_restart(config);
        assert!(matches!(outcome, Outcome::Finished(_)));

        let mut joined = first.points.clone();
        joined.extend(second.points);
        assert_eq!(
            without_timing(&joined),
            without_timing(&whole.points),
            "{env}"
        );
    }
}

#[test]
fn checkpoint_rejects_garbage_and_loads_the_trained_model() {
    assert!(matches!(
        Checkpoint::from_bytes(b"not a checkpoint"),
        Err(TrainError::Checkpoint(_))
    ));
    let (rec, _) = run(short_config(
        "CartPole-v1",
        Algorithm::CpPpo,
        2,
        BackendKind::Flex,
    ));
    let checkpoint = rec.checkpoints.last().unwrap();
    let bytes = checkpoint.to_bytes();
    assert!(
        matches!(
            Checkpoint::from_bytes(&bytes[..bytes.len() - 10]),
            Err(TrainError::Checkpoint(_))
        ),
        "truncated"
    );
    let back = Checkpoint::from_bytes(&bytes).unwrap();
    assert_eq!(&back, checkpoint);
    let device = cp_ppo::agent::device::device_for(BackendKind::Flex).unwrap();
    let (_model, spec) = back.load_model(&device).unwrap();
    assert!(spec.uncertainty_head);
    let calibrator = back.calibration().unwrap().unwrap();
    assert!(calibrator.q_hat().is_finite());
}

/// Learning, at the paper's presets: PPO balances CartPole within 200k steps.
#[test]
fn ppo_solves_cartpole_with_the_paper_preset() {
    let config = TrainConfig {
        seed: 0,
        ..TrainConfig::preset("CartPole-v1", Algorithm::Ppo).unwrap()
    };
    let (_, outcome) = run(config);
    let Outcome::Finished(result) = outcome else {
        panic!()
    };
    assert!(
        result.final_reward >= 475.0,
        "final reward {}",
        result.final_reward
    );
}
