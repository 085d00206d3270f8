//! A certification against its floor and against the training it certifies, per env at its
//! preset (CP-PPO), on the same threads.
//!
//! `cargo bench --bench certification [-- [ENV ...] [--threads N] [--seed S]]` (every preset env
//! by default; one thread, as a worker trains): each env trains at its preset, then its final
//! checkpoint is certified with the preset's `certify_episodes` and `certify_test_episodes`, as a
//! job's own certification is. Per env it prints:
//!   - the training's wall time (rollouts, updates and evaluations: what a user waits for);
//!   - the certification's wall time, its env steps and episodes;
//!   - its floors: `env` the time the certification itself spent inside the env's resets and
//!     steps (per thread), the env at its own speed on the states the policy visits; `const` the
//!     time to play the same number of episodes and env steps with a constant action (one reset
//!     per episode, each stepped on past its end as a certification steps on past the time
//!     limit), on the same threads: the floor, cheaper than `env` where the physics'
//!     cost depends on the state (a Box2D body at rest sleeps); the critic's batched forwards
//!     of the drawn states (milliseconds) are left out of both; goal: certification / floor
//!     <= 1.25;
//!   - certification / training (goal: at most 0.25 where the episodes allow; docs/RESULTS.md).
//!
//! The whole run takes about ten minutes on one thread: the training dominates it.

use std::time::Instant;

use cp_ppo::agent::certify::{Certification, CertifyOptions, FrozenPolicy};
use cp_ppo::agent::config::{Algorithm, TrainConfig};
use cp_ppo::agent::stop::StopSignal;
use cp_ppo::agent::trainer::{NoObserver, Outcome, Trainer};
use cp_ppo::env::{self, OwnedAction, Space};

/// The constant action of `space`: index 0, or the box's centre.
fn constant_action(space: &Space) -> OwnedAction {
    match space {
        Space::Discrete { .. } => OwnedAction::Discrete(0),
        Space::Box { low, high } => {
            OwnedAction::Continuous(low.iter().zip(high).map(|(l, h)| (l + h) / 2.0).collect())
        }
    }
}

/// Seconds to play `episodes` episodes of `steps` env steps in all with a constant action, on
/// `threads` threads (episodes dealt out round robin, steps shared out evenly).
fn floor_seconds(env_id: &str, episodes: usize, steps: u64, threads: usize) -> f64 {
    let per_episode = steps / episodes as u64;
    let started = Instant::now();
    std::thread::scope(|scope| {
        for thread in 0..threads {
            scope.spawn(move || {
                let mut env = env::make(env_id).expect("a built-in env");
                let action = constant_action(&env.action_space());
                for episode in (thread..episodes).step_by(threads) {
                    env.reset(Some(episode as u64)).expect("reset");
                    for _ in 0..per_episode {
                        std::hint::black_box(env.step(action.as_action()).expect("step"));
                    }
                }
            });
        }
    });
    started.elapsed().as_secs_f64()
}

/// Trains `env`'s preset and certifies its final checkpoint: (training seconds, certification).
fn train_and_certify(env: &str, seed: u64, threads: usize) -> (f64, Certification) {
    let config = TrainConfig {
        seed,
        ..TrainConfig::preset(env, Algorithm::CpPpo).expect("preset")
    };
    let options = CertifyOptions::of_run(&config).expect("the preset certifies");
    let mut trainer = Trainer::new(config).expect("config");
    let started = Instant::now();
    let outcome = trainer
        .run(&mut NoObserver, &StopSignal::default())
        .expect("run");
    assert!(matches!(outcome, Outcome::Finished(_)), "never stopped");
    let train_seconds = started.elapsed().as_secs_f64();
    let policy =
        FrozenPolicy::from_checkpoint(&trainer.checkpoint().expect("checkpoint")).expect("policy");
    let certification = policy
        .certify(&options, threads, &StopSignal::default(), &|_| {})
        .expect("certification")
        .expect("never stopped");
    (train_seconds, certification)
}

fn main() {
    // `cargo bench` passes `--bench`; env ids and `--threads N` / `--seed S` are ours.
    let mut args = std::env::args().skip(1).filter(|a| a != "--bench");
    let (mut envs, mut threads, mut seed) = (Vec::new(), 1, 0);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--threads" => {
                threads = args
                    .next()
                    .and_then(|t| t.parse().ok())
                    .expect("--threads N")
            }
            "--seed" => seed = args.next().and_then(|s| s.parse().ok()).expect("--seed S"),
            env => envs.push(env.to_string()),
        }
    }
    if envs.is_empty() {
        envs = env::ids().iter().map(|id| id.to_string()).collect();
    }
    println!(
        "{threads} thread(s), seed {seed}; certification / floor goal <= 1.25, certification / \
         training goal <= 0.25"
    );
    println!(
        "{:<17} {:>8} {:>8} {:>6} {:>10} {:>7} {:>8} {:>9} {:>9} {:>9}",
        "env",
        "train s",
        "cert s",
        "eps",
        "env steps",
        "env s",
        "const s",
        "cert/env",
        "cert/cst",
        "cert/trn"
    );
    for env in &envs {
        let (train_seconds, certification) = train_and_certify(env, seed, threads);
        let options = certification.options;
        let episodes = options.episodes + options.test_episodes;
        let constant = floor_seconds(env, episodes, certification.env_steps, threads);
        let in_env = certification.env_seconds / threads as f64;
        println!(
            "{env:<17} {train_seconds:>8.1} {:>8.2} {episodes:>6} {:>10} {in_env:>7.2} {constant:>8.2} {:>8.3}x {:>8.3}x {:>8.3}x",
            certification.seconds,
            certification.env_steps,
            certification.seconds / in_env,
            certification.seconds / constant,
            certification.seconds / train_seconds,
        );
    }
}
