//! Env steps per second of full training runs (rollout + update, evaluation excluded) at the
//! paper's presets, PPO against CP-PPO, and CP-PPO's wall-time overhead as a ratio.
//!
//! `cargo bench --bench training [-- STEPS REPS]`: each (env, algorithm) runs REPS times
//! (default 3), interleaved so that machine load hits both algorithms alike; medians are shown.

use std::sync::atomic::AtomicBool;

use cp_ppo::agent::trainer::NoObserver;
use cp_ppo::agent::{Algorithm, Outcome, TrainConfig, Trainer};

fn steps_per_second(env: &str, algorithm: Algorithm, steps: u64, seed: u64) -> f64 {
    let config = TrainConfig {
        total_steps: steps,
        seed,
        // One evaluation only: the benchmark measures training, and evaluation is excluded anyway.
        n_evaluations: 1,
        ..TrainConfig::preset(env, algorithm).expect("preset")
    };
    let mut trainer = Trainer::new(config).expect("config");
    match trainer
        .run(&mut NoObserver, &AtomicBool::new(false))
        .expect("run")
    {
        Outcome::Finished(result) => result.steps_per_second,
        Outcome::Cancelled => unreachable!("never cancelled"),
    }
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

fn main() {
    // `cargo bench` passes `--bench`; positional numbers override the defaults.
    let numbers: Vec<u64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let steps = numbers.first().copied().unwrap_or(40_960);
    let reps = numbers.get(1).copied().unwrap_or(3);
    println!(
        "{:<14} {:>12} {:>12} {:>10}",
        "env", "ppo steps/s", "cp-ppo st/s", "overhead"
    );
    for env in ["CartPole-v1", "Pendulum-v1"] {
        let (mut ppo, mut cp) = (Vec::new(), Vec::new());
        for rep in 0..reps {
            ppo.push(steps_per_second(env, Algorithm::Ppo, steps, rep));
            cp.push(steps_per_second(env, Algorithm::CpPpo, steps, rep));
        }
        let ratios: Vec<f64> = ppo.iter().zip(&cp).map(|(p, c)| p / c).collect();
        let (lo, hi) = ratios
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), &r| (l.min(r), h.max(r)));
        println!(
            "{env:<14} {:>12.0} {:>12.0} {:>9.3}x  (CP-PPO wall time / PPO, per-rep range {lo:.3}-{hi:.3})",
            median(ppo),
            median(cp),
            median(ratios),
        );
    }
}
