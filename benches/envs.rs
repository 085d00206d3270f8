//! `cargo bench --bench envs [-- STEPS]`: raw env steps per second of every registered env, no
//! agent in the loop, with the protocol of `benches/gym_env_speed.py` (actions drawn before the
//! clock starts, resets at episode ends timed with the steps), one JSON line per env.
//! `benches/env_speed.sh` runs both and prints the ratio against Gymnasium measured in the same run.

use std::time::Instant;

use cp_ppo::env::{self, OwnedAction};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const SEED: u64 = 0;

fn steps_per_second(id: &str, steps: usize) -> f64 {
    let mut env = env::make(id).expect("registered");
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let space = env.action_space();
    let actions: Vec<OwnedAction> = (0..steps).map(|_| space.sample(&mut rng)).collect();
    let start = Instant::now();
    env.reset(Some(SEED)).unwrap();
    for action in &actions {
        let step = env.step(action.as_action()).expect("valid action");
        if step.terminated || step.truncated {
            env.reset(None).unwrap();
        }
    }
    steps as f64 / start.elapsed().as_secs_f64()
}

fn main() {
    // `cargo bench` passes `--bench`; the first plain number is the step count.
    let steps = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(50_000);
    for id in env::ids() {
        let rate = steps_per_second(id, steps);
        println!(
            "{}",
            serde_json::json!({"env": id, "steps_per_second": rate, "steps": steps})
        );
    }
}
