//! Env steps per second of full training runs (rollout + update, evaluation excluded) at the
//! paper's presets, PPO against CP-PPO, and CP-PPO's wall-time overhead as a ratio.
//!
//! `cargo bench --bench training [-- STEPS REPS]`: each (env, algorithm) runs REPS times
//! (default 3), interleaved so that machine load hits both algorithms alike; medians are shown.
//! Last, the cost of the uncertainty head's hidden layer alone (a 64x64 Linear's matrix
//! products, forward and backward, at batch 64) against a PPO minibatch: a floor under CP-PPO's
//! overhead that no reorganisation of the other ops removes.

use std::time::Instant;

use burn::tensor::{Device, Tensor, TensorData};

use cp_ppo::agent::config::{Algorithm, TrainConfig};
use cp_ppo::agent::stop::StopSignal;
use cp_ppo::agent::trainer::{NoObserver, Outcome, Trainer};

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
        .run(&mut NoObserver, &StopSignal::default())
        .expect("run")
    {
        Outcome::Finished(result) => result.steps_per_second,
        Outcome::Stopped | Outcome::Abandoned => unreachable!("never stopped"),
    }
}

/// Microseconds of one 64x64 layer's forward and backward at batch 64 in a burn-flex graph: the
/// product, the gradients with respect to the weight and the input, and the graph's upkeep.
fn head_layer_micros() -> f64 {
    let device = Device::flex().autodiff();
    let square = |value: f32| {
        Tensor::<2>::from_data(TensorData::new(vec![value; 64 * 64], [64, 64]), &device)
            .require_grad()
    };
    let (features, weight) = (square(0.5), square(0.01));
    let reps = 20_000;
    let started = Instant::now();
    for _ in 0..reps {
        let grads = features.clone().matmul(weight.clone()).sum().backward();
        std::hint::black_box((weight.grad(&grads), features.grad(&grads)));
    }
    started.elapsed().as_secs_f64() * 1e6 / reps as f64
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
    let mut minibatch_micros = Vec::new();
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
        let ppo_median = median(ppo);
        println!(
            "{env:<14} {:>12.0} {:>12.0} {:>9.3}x  (CP-PPO wall time / PPO, per-rep range {lo:.3}-{hi:.3})",
            ppo_median,
            median(cp),
            median(ratios),
        );
        minibatch_micros.push((env, ppo_minibatch_micros(env, ppo_median)));
    }
    let layer = head_layer_micros();
    println!("the uncertainty head's 64x64 layer, forward + backward at batch 64: {layer:.1} us");
    for (env, minibatch) in minibatch_micros {
        println!(
            "  {env}: {:.0}% of a PPO minibatch ({minibatch:.0} us of training time each, rollout included)",
            100.0 * layer / minibatch
        );
    }
}

/// Training time per minibatch update of PPO at `steps_per_second`, the rollout shared out.
fn ppo_minibatch_micros(env: &str, steps_per_second: f64) -> f64 {
    let config = TrainConfig::preset(env, Algorithm::Ppo).expect("preset");
    let rollout = config.rollout_size() as f64;
    let minibatches = config.n_epochs as f64 * (rollout / config.batch_size as f64).ceil();
    rollout / steps_per_second * 1e6 / minibatches
}
