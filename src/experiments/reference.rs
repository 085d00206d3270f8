//! Fixed reference scores per env, for normalising returns across envs (an IQM over envs):
//! 0 is a uniformly random policy's mean return, 1 a solved score. Fixed, so that a
//! normalised score does not move with the set of runs compared (min-max over the runs did).

/// (env, random policy's mean return, solved score).
///
/// - Random: uniform actions over the action space, 100 episodes (reset seeds 0..99, actions
///   from ChaCha8 seed 0) on this crate's envs; a test plays them again. Gymnasium's own envs
///   give the same within sampling error (CartPole 23.7, Pendulum -1207.6, Acrobot -497.1 with
///   its action_space.sample()).
/// - Solved: Gymnasium's `reward_threshold` of the env's registration, where it has one;
///   Pendulum-v1 registers none, and -150 is what well-tuned agents reach (the RL Zoo's PPO
///   about -172, its SAC about -150).
pub const REFERENCE_SCORES: [(&str, f64, f64); 5] = [
    ("CartPole-v1", 19.8, 475.0),
    ("Pendulum-v1", -1198.3, -150.0),
    ("Acrobot-v1", -497.4, -100.0),
    ("LunarLander-v3", -174.9, 200.0),
    ("BipedalWalker-v3", -97.7, 300.0),
];

/// `score` of `env` on the reference scale (random 0, solved 1); None for an env without one.
pub fn normalised(env: &str, score: f64) -> Option<f64> {
    let (_, random, solved) = REFERENCE_SCORES.iter().find(|(e, _, _)| *e == env)?;
    Some((score - random) / (solved - random))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{Action, Space, make};
    use rand::{Rng, SeedableRng};

    /// The random scores are this protocol's measurement, to the decimal.
    #[test]
    fn the_random_scores_are_those_a_random_policy_gets() {
        for (env, random, _) in REFERENCE_SCORES {
            let mut env_ = make(env).unwrap();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
            let space = env_.action_space();
            let mut total = 0.0;
            for episode in 0..100 {
                env_.reset(Some(episode)).unwrap();
                loop {
                    let step = match &space {
                        Space::Discrete { n } => {
                            env_.step(Action::Discrete(rng.random_range(0..*n)))
                        }
                        Space::Box { low, high, .. } => {
                            let action: Vec<f32> = low
                                .iter()
                                .zip(high)
                                .map(|(l, h)| rng.random_range(*l..*h))
                                .collect();
                            env_.step(Action::Continuous(&action))
                        }
                    }
                    .unwrap();
                    total += step.reward;
                    if step.terminated || step.truncated {
                        break;
                    }
                }
            }
            let mean = total / 100.0;
            assert!((mean - random).abs() < 0.05, "{env}: {mean:.2} vs {random}");
        }
    }

    #[test]
    fn a_random_policy_scores_0_and_a_solved_one_1() {
        assert_eq!(normalised("CartPole-v1", 19.8), Some(0.0));
        assert_eq!(normalised("Acrobot-v1", -100.0), Some(1.0));
        assert_eq!(normalised("FrozenLake-v1", 0.5), None);
    }
}
