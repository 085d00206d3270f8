//! Fidelity against the real Gymnasium: every episode recorded by
//! `tests/fixtures/gen_gymnasium.py` is replayed from its recorded initial state with its recorded
//! actions, and each step's observation, reward and flags must agree.
//!
//! Agreement means: flags identical; observation components and rewards within 1e-6 relative, with
//! an absolute floor of 1e-9 for values near 0 (a sine of a nearly zero angle, say), where a
//! relative bound would demand more than float32 can hold.
//!
//! The envs repeat NumPy's operations in NumPy's order with the same C library calls, so on the
//! kind of platform the fixtures were recorded on (x86_64 Linux, glibc) every step also agrees bit
//! for bit; `bit_exact_on_x86_64_linux_gnu` holds that. Tolerance alone would not notice, for
//! example, Pendulum squaring with `x * x` instead of NumPy's `pow` (761 of its 4800 steps then
//! differ in the last bits, all within 1e-6).

mod common;

use common::{Exact, read_fixture};
use cp_ppo::env::{self, Action};
use serde::Deserialize;

const RELATIVE_TOLERANCE: f64 = 1e-6;
const ABSOLUTE_FLOOR: f64 = 1e-9;

#[derive(Deserialize)]
struct Fixture {
    env: String,
    gymnasium: String,
    numpy: String,
    episodes: Vec<Episode>,
}

#[derive(Deserialize)]
struct Episode {
    policy: String,
    seed: u64,
    initial_state: Vec<Exact>,
    reset_obs: Vec<Exact>,
    actions: Vec<RecordedAction>,
    obs: Vec<Vec<Exact>>,
    rewards: Vec<Exact>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RecordedAction {
    Discrete(usize),
    Continuous(Vec<Exact>),
}

/// How far one replayed episode agreed with Gymnasium.
struct Agreement {
    steps: usize,
    /// Steps agreeing bit for bit before the first that does not.
    exact_prefix: usize,
    /// Steps agreeing within tolerance before the first that does not.
    close_prefix: usize,
    /// What differed at the step ending `close_prefix`, if any.
    first_difference: Option<String>,
}

fn load(id: &str) -> Fixture {
    let text = read_fixture(&format!("{id}.json"), "gen_gymnasium.py");
    let fixture: Fixture = serde_json::from_str(&text).expect("fixture parses");
    assert_eq!(fixture.env, id);
    assert!(
        fixture.gymnasium.starts_with("1."),
        "fixtures come from Gymnasium 1.x"
    );
    fixture
}

fn close(got: f64, want: f64) -> bool {
    (got - want).abs() <= RELATIVE_TOLERANCE * got.abs().max(want.abs()) + ABSOLUTE_FLOOR
}

/// Compares one step; `Err` names the first difference beyond tolerance, `Ok(exact)` tells whether
/// the step also agreed bit for bit.
fn compare_step(got: &env::Step, episode: &Episode, t: usize) -> Result<bool, String> {
    let want_obs: Vec<f64> = episode.obs[t].iter().map(|v| v.0).collect();
    let got_obs: Vec<f64> = got.obs.iter().map(|&v| f64::from(v)).collect();
    let want_reward = episode.rewards[t].0;
    let flags = (got.terminated, got.truncated);
    if flags != (episode.terminated[t], episode.truncated[t]) {
        return Err(format!(
            "flags {flags:?}, Gymnasium {:?}",
            (episode.terminated[t], episode.truncated[t])
        ));
    }
    if got_obs.len() != want_obs.len() || !got_obs.iter().zip(&want_obs).all(|(&g, &w)| close(g, w))
    {
        return Err(format!("obs {got_obs:?}, Gymnasium {want_obs:?}"));
    }
    if !close(got.reward, want_reward) {
        return Err(format!("reward {}, Gymnasium {want_reward}", got.reward));
    }
    let exact = got_obs
        .iter()
        .zip(&want_obs)
        .all(|(g, w)| g.to_bits() == w.to_bits())
        && got.reward.to_bits() == want_reward.to_bits();
    Ok(exact)
}

fn replay(id: &str, episode: &Episode) -> Agreement {
    let mut env = env::make(id).expect("registered id");
    env.reset(Some(0)).unwrap();
    let state: Vec<f64> = episode.initial_state.iter().map(|v| v.0).collect();
    let reset_obs = env.set_state(&state).expect("recorded state is valid");
    // Gymnasium's Acrobot takes cos/sin of its float32 reset state in float32; ours are float64
    // rounded to float32, which can differ by one float32 ulp, well inside the tolerance.
    for (&got, want) in reset_obs.iter().zip(&episode.reset_obs) {
        assert!(
            close(f64::from(got), want.0),
            "{id} seed {}: reset obs {reset_obs:?}",
            episode.seed
        );
    }

    let mut agreement = Agreement {
        steps: episode.actions.len(),
        exact_prefix: 0,
        close_prefix: 0,
        first_difference: None,
    };
    let mut still_exact = true;
    for (t, recorded) in episode.actions.iter().enumerate() {
        let continuous: Vec<f32>;
        let action = match recorded {
            RecordedAction::Discrete(index) => Action::Discrete(*index),
            RecordedAction::Continuous(values) => {
                // The generator recorded float32 actions, so this cast is exact.
                continuous = values.iter().map(|v| v.0 as f32).collect();
                Action::Continuous(&continuous)
            }
        };
        let step = env.step(action).expect("recorded action is valid");
        match compare_step(&step, episode, t) {
            Ok(exact) => {
                still_exact &= exact;
                agreement.exact_prefix += usize::from(still_exact);
                agreement.close_prefix += 1;
            }
            Err(difference) => {
                agreement.first_difference = Some(format!("step {t}: {difference}"));
                break;
            }
        }
    }
    agreement
}

/// Replays every episode of `id`'s fixture; asserts each agrees within tolerance for its first
/// `horizon(episode_length)` steps and returns (steps, bit-exact steps).
fn check_env(id: &str, horizon: impl Fn(usize) -> usize) -> (usize, usize) {
    let fixture = load(id);
    let (mut steps, mut exact) = (0, 0);
    for episode in &fixture.episodes {
        let agreement = replay(id, episode);
        let required = horizon(agreement.steps);
        assert!(
            agreement.close_prefix >= required,
            "{id} ({} policy, seed {}) left Gymnasium {} (NumPy {}) after {} of the {required} steps that \
             must agree; {}",
            episode.policy,
            episode.seed,
            fixture.gymnasium,
            fixture.numpy,
            agreement.close_prefix,
            agreement.first_difference.as_deref().unwrap_or("")
        );
        steps += agreement.steps;
        exact += agreement.exact_prefix;
    }
    println!(
        "{id}: {} episodes, {steps} steps within tolerance, {exact} bit-exact (Gymnasium {}, NumPy {})",
        fixture.episodes.len(),
        fixture.gymnasium,
        fixture.numpy
    );
    (steps, exact)
}

/// The fixture exercises both ways an episode can end, so the flags are really tested.
fn assert_endings(id: &str, terminated: bool, truncated: bool) {
    let fixture = load(id);
    let ends = |flag: fn(&Episode) -> bool| fixture.episodes.iter().any(flag);
    assert_eq!(
        ends(|e| e.terminated.last() == Some(&true)),
        terminated,
        "{id} terminations"
    );
    assert_eq!(
        ends(|e| e.truncated.last() == Some(&true)),
        truncated,
        "{id} truncations"
    );
}

#[test]
fn cartpole_matches_gymnasium_step_for_step() {
    assert_endings("CartPole-v1", true, true);
    check_env("CartPole-v1", |length| length);
}

#[test]
fn pendulum_matches_gymnasium_step_for_step() {
    assert_endings("Pendulum-v1", false, true);
    check_env("Pendulum-v1", |length| length);
}

/// Acrobot amplifies differences, so the horizon matters. Measured with Gymnasium on these
/// fixtures: a one-ulp change of the initial state, or a one-ulp error injected at every step (what
/// another libm's sin or pow could cause), grows to at most 2e-8 within the 500-step limit
/// (typically 1e-13), far inside the tolerance; so the whole episode must agree, termination
/// included, not just a prefix. Episodes longer than the limit could part (the worst one grew
/// about a billionfold in 500 steps).
#[test]
fn acrobot_matches_gymnasium_over_whole_episodes() {
    assert_endings("Acrobot-v1", true, true);
    check_env("Acrobot-v1", |length| length);
}

/// Bit-for-bit agreement of every step, where the C library is the fixtures' kind: it rules out
/// arithmetic that is merely close (see the file's header). Another libm may round sin, cos or pow
/// one ulp differently, which is why the tests above only ask for the tolerance.
#[cfg(all(target_arch = "x86_64", target_os = "linux", target_env = "gnu"))]
#[test]
fn bit_exact_on_x86_64_linux_gnu() {
    for id in ["CartPole-v1", "Pendulum-v1", "Acrobot-v1"] {
        let (steps, exact) = check_env(id, |length| length);
        assert_eq!(
            exact,
            steps,
            "{id}: {} of {steps} steps differ in the last bits",
            steps - exact
        );
    }
}
