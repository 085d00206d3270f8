//! Fidelity of LunarLander-v3 and BipedalWalker-v3 against the real Gymnasium (with pybox2d
//! 2.3.10), from the data `tests/fixtures/gen_box2d.py` recorded.
//!
//! Exact trajectories cannot be expected across two builds of a physics engine over long horizons,
//! so the proof is statistical, plus a short-horizon check:
//! - episode returns and lengths under a seeded uniform-random policy (1000 episodes; for
//!   BipedalWalker also on the hardcore terrain) and under Gymnasium's heuristic controllers (100
//!   episodes): two-sample Kolmogorov-Smirnov tests must not reject at 1%, and the means must
//!   agree within 4 standard errors of their difference;
//! - recorded scenarios (10 random, 5 heuristic per env, and 5 random on BipedalWalker's hardcore
//!   terrain), replayed from the very random draws
//!   Gymnasium made (terrain, initial force, engine dispersion) with the same actions: the reset
//!   observation and the first steps must agree, with the tolerances below.
//!
//! Tolerances, as measured (largest absolute gap of any observation component or reward):
//! - LunarLander-v3: bit for bit over the first 50 steps of every scenario, since the same engine
//!   gets the same float32 inputs and the lander is still in free flight; once legs touch the
//!   ground gaps of up to 1.6e-4 appear, so whole episodes are held to 1e-3 with identical flags.
//! - BipedalWalker-v3: the walker stands on the ground from the first step, and contact solving
//!   differs in the last bits between Box2D 2.3.1 (ours) and pybox2d 2.3.10's build: reset
//!   observations within 4e-7 (a few float32 ulps), then about 1e-6 per step, 1e-4 by step 50.
//!   Beyond that the gait's contacts amplify these chaotically (1e-2 by step 100), which is why
//!   the proof for long horizons is the statistical one.
//!
//! Our RNG is not NumPy's, so the statistical samples come from different seeds on each side; that
//! is the point of comparing distributions.

mod common;

use common::{Exact, read_fixture};
use cp_ppo::env::{self, EnvOptions, OwnedAction};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

/// KS rejection level.
const SIGNIFICANCE: f64 = 0.01;
/// Allowed gap between the two means, in standard errors of the difference.
const MEAN_GAP_IN_SE: f64 = 4.0;
/// Steps of each scenario compared one by one against a tight tolerance.
const SHORT_HORIZON: usize = 50;

#[derive(Deserialize)]
struct Fixture {
    env: String,
    gymnasium: String,
    box2d: String,
    random: Sample,
    heuristic: Sample,
    /// BipedalWalker only: random play on the hardcore terrain.
    random_hardcore: Option<Sample>,
    scenarios: Vec<Scenario>,
}

#[derive(Deserialize)]
struct Sample {
    episodes: usize,
    returns: Vec<Exact>,
    lengths: Vec<usize>,
}

#[derive(Deserialize)]
struct Scenario {
    /// `gym.make` keyword arguments.
    options: EnvOptions,
    policy: String,
    seed: u64,
    draws: Vec<Exact>,
    reset_observation: Vec<Exact>,
    actions: Vec<RecordedAction>,
    observations: Vec<Vec<Exact>>,
    rewards: Vec<Exact>,
    terminated: Vec<bool>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RecordedAction {
    Discrete(usize),
    Continuous(Vec<Exact>),
}

impl RecordedAction {
    fn owned(&self) -> OwnedAction {
        match self {
            RecordedAction::Discrete(index) => OwnedAction::Discrete(*index),
            RecordedAction::Continuous(values) => {
                OwnedAction::Continuous(values.iter().map(|v| v.0 as f32).collect())
            }
        }
    }
}

fn load(id: &str) -> Fixture {
    let text = read_fixture(&format!("{id}.box2d.json"), "gen_box2d.py");
    let fixture: Fixture = serde_json::from_str(&text).expect("fixture parses");
    assert_eq!(fixture.env, id);
    assert!(fixture.gymnasium.starts_with("1."), "{}", fixture.gymnasium);
    assert!(fixture.box2d.starts_with("2.3"), "{}", fixture.box2d);
    fixture
}

/// Returns and lengths of our env over `episodes` episodes, each reset with its own seed, under a
/// uniform-random policy or Gymnasium's heuristic controller.
fn play(
    id: &str,
    options: &EnvOptions,
    episodes: usize,
    heuristic: bool,
    seed: u64,
) -> (Vec<f64>, Vec<f64>) {
    let mut env = env::make_with(id, options).expect("registered");
    let space = env.action_space();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut returns, mut lengths) = (Vec::new(), Vec::new());
    for episode in 0..episodes {
        let mut obs = env.reset(Some(seed + episode as u64)).unwrap();
        let mut controller = heuristic.then(|| env::heuristic_controller(env.as_ref()).unwrap());
        let (mut total, mut length) = (0.0, 0);
        loop {
            let action = match &mut controller {
                Some(controller) => controller.act(&obs),
                None => space.sample(&mut rng),
            };
            let step = env.step(action.as_action()).expect("valid action");
            total += step.reward;
            length += 1;
            obs = step.obs;
            if step.terminated || step.truncated {
                break;
            }
        }
        returns.push(total);
        lengths.push(length as f64);
    }
    (returns, lengths)
}

/// Two-sample Kolmogorov-Smirnov statistic D and its asymptotic p-value (with Stephens'
/// small-sample correction). Ties (episode lengths) make the test conservative.
fn ks_test(a: &[f64], b: &[f64]) -> (f64, f64) {
    let sorted = |xs: &[f64]| {
        let mut xs = xs.to_vec();
        xs.sort_by(f64::total_cmp);
        xs
    };
    let (a, b) = (sorted(a), sorted(b));
    let (n, m) = (a.len() as f64, b.len() as f64);
    let (mut i, mut j, mut d) = (0, 0, 0.0f64);
    while i < a.len() && j < b.len() {
        let x = a[i].min(b[j]);
        while i < a.len() && a[i] <= x {
            i += 1;
        }
        while j < b.len() && b[j] <= x {
            j += 1;
        }
        d = d.max((i as f64 / n - j as f64 / m).abs());
    }
    let en = (n * m / (n + m)).sqrt();
    let lambda = (en + 0.12 + 0.11 / en) * d;
    let p = (1..=100)
        .map(|k| {
            let k = k as f64;
            2.0 * (-1f64).powf(k - 1.0) * (-2.0 * k * k * lambda * lambda).exp()
        })
        .sum::<f64>()
        .clamp(0.0, 1.0);
    (d, p)
}

fn mean_and_se(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Same-distribution checks of one statistic; the message shows both sides.
fn assert_same_distribution(what: &str, ours: &[f64], gymnasium: &[f64]) {
    let (d, p) = ks_test(ours, gymnasium);
    let (mean_ours, se_ours) = mean_and_se(ours);
    let (mean_gym, se_gym) = mean_and_se(gymnasium);
    let gap = (mean_ours - mean_gym).abs() / se_ours.hypot(se_gym);
    let report = format!(
        "{what}: ours {mean_ours:.2} +- {se_ours:.2} (n={}), Gymnasium {mean_gym:.2} +- {se_gym:.2} \
         (n={}); KS D={d:.4} p={p:.4}; means {gap:.2} SE apart",
        ours.len(),
        gymnasium.len()
    );
    println!("{report}");
    assert!(p >= SIGNIFICANCE, "KS rejects at 1%: {report}");
    assert!(gap <= MEAN_GAP_IN_SE, "means differ: {report}");
}

/// Which of a fixture's samples to compare with.
#[derive(Clone, Copy)]
enum Play {
    Random,
    Heuristic,
    RandomHardcore,
}

fn check_sample(id: &str, play_kind: Play) {
    let fixture = load(id);
    let (sample, heuristic, options, name) = match play_kind {
        Play::Random => (&fixture.random, false, EnvOptions::new(), "random"),
        Play::Heuristic => (&fixture.heuristic, true, EnvOptions::new(), "heuristic"),
        Play::RandomHardcore => (
            fixture.random_hardcore.as_ref().expect("a hardcore sample"),
            false,
            serde_json::json!({"hardcore": true})
                .as_object()
                .cloned()
                .unwrap_or_default(),
            "random hardcore",
        ),
    };
    assert_eq!(sample.returns.len(), sample.episodes);
    let (returns, lengths) = play(id, &options, sample.episodes, heuristic, 1_000_000);
    let gym_returns: Vec<f64> = sample.returns.iter().map(|r| r.0).collect();
    let gym_lengths: Vec<f64> = sample.lengths.iter().map(|&l| l as f64).collect();
    assert_same_distribution(&format!("{id} {name} return"), &returns, &gym_returns);
    assert_same_distribution(&format!("{id} {name} length"), &lengths, &gym_lengths);
}

#[test]
fn lunar_lander_random_play_scores_like_gymnasium() {
    check_sample("LunarLander-v3", Play::Random);
}

#[test]
fn lunar_lander_heuristic_lands_like_gymnasium() {
    check_sample("LunarLander-v3", Play::Heuristic);
}

#[test]
fn bipedal_walker_random_play_scores_like_gymnasium() {
    check_sample("BipedalWalker-v3", Play::Random);
}

#[test]
fn bipedal_walker_heuristic_walks_like_gymnasium() {
    check_sample("BipedalWalker-v3", Play::Heuristic);
}

#[test]
fn bipedal_walker_hardcore_random_play_scores_like_gymnasium() {
    check_sample("BipedalWalker-v3", Play::RandomHardcore);
}

/// Largest absolute difference between our replay of `scenario` and Gymnasium's, over the reset
/// observation and each of the first `horizon` steps (observation and reward); flags must match.
fn scenario_gaps(id: &str, scenario: &Scenario, horizon: usize) -> Vec<f64> {
    let draws: Vec<f64> = scenario.draws.iter().map(|d| d.0).collect();
    let actions: Vec<OwnedAction> = scenario.actions.iter().map(RecordedAction::owned).collect();
    let replay = env::replay_with_draws(id, &scenario.options, &draws, &actions)
        .unwrap_or_else(|e| panic!("{id} seed {}: {e}", scenario.seed));
    assert_eq!(
        replay.draws_used,
        draws.len(),
        "{id} seed {}",
        scenario.seed
    );
    let gap = |ours: &[f32], theirs: &[Exact]| {
        assert_eq!(ours.len(), theirs.len());
        ours.iter()
            .zip(theirs)
            .map(|(&o, t)| (f64::from(o) - t.0).abs())
            .fold(0.0, f64::max)
    };
    let mut gaps = vec![gap(&replay.reset_obs, &scenario.reset_observation)];
    for (t, step) in replay.steps.iter().enumerate().take(horizon) {
        let context = format!("{id} {} seed {} step {t}", scenario.policy, scenario.seed);
        assert_eq!(step.terminated, scenario.terminated[t], "{context}");
        let reward_gap = (step.reward - scenario.rewards[t].0).abs();
        gaps.push(gap(&step.obs, &scenario.observations[t]).max(reward_gap));
    }
    gaps
}

/// How closely one env's replays must follow Gymnasium's: the reset observation, the first
/// `SHORT_HORIZON` steps, and (if given) the whole recorded episode.
struct Tolerances {
    reset: f64,
    short_horizon: f64,
    whole_episode: Option<f64>,
}

fn check_scenarios(id: &str, tolerances: Tolerances) {
    let fixture = load(id);
    assert!(fixture.scenarios.len() >= 10);
    for scenario in &fixture.scenarios {
        let horizon = match tolerances.whole_episode {
            Some(_) => scenario.actions.len(),
            None => SHORT_HORIZON,
        };
        let gaps = scenario_gaps(id, scenario, horizon);
        let worst = |steps: std::ops::RangeInclusive<usize>| {
            gaps[steps].iter().copied().fold(0.0, f64::max)
        };
        let short = worst(1..=SHORT_HORIZON.min(gaps.len() - 1));
        let context = format!(
            "{id} {} {:?} seed {}",
            scenario.policy, scenario.options, scenario.seed
        );
        println!(
            "{context}: reset gap {:.1e}, worst over {SHORT_HORIZON} steps {short:.1e}, over all              {} compared {:.1e}",
            gaps[0],
            gaps.len() - 1,
            worst(0..=gaps.len() - 1)
        );
        assert!(gaps[0] <= tolerances.reset, "{context}: reset {gaps:?}");
        assert!(short <= tolerances.short_horizon, "{context}: {gaps:?}");
        if let Some(tolerance) = tolerances.whole_episode {
            assert!(
                worst(0..=gaps.len() - 1) <= tolerance,
                "{context}: {gaps:?}"
            );
        }
    }
}

#[test]
fn lunar_lander_follows_gymnasiums_trajectories_from_the_same_draws() {
    check_scenarios(
        "LunarLander-v3",
        Tolerances {
            reset: 0.0,
            short_horizon: 0.0,
            whole_episode: Some(1e-3),
        },
    );
}

#[test]
fn bipedal_walker_follows_gymnasiums_trajectories_from_the_same_draws() {
    check_scenarios(
        "BipedalWalker-v3",
        Tolerances {
            reset: 4e-7,
            short_horizon: 5e-4,
            whole_episode: None,
        },
    );
}

#[test]
fn ks_test_tells_shifted_samples_apart() {
    let a: Vec<f64> = (0..1000).map(|i| i as f64 / 1000.0).collect();
    let same: Vec<f64> = (0..1000).map(|i| (i as f64 + 0.5) / 1000.0).collect();
    let shifted: Vec<f64> = a.iter().map(|x| x + 0.1).collect();
    assert!(ks_test(&a, &same).1 > 0.99);
    let (d, p) = ks_test(&a, &shifted);
    assert!((d - 0.1).abs() < 2e-3, "{d}");
    assert!(p < 1e-3, "{p}");
}
