//! The paper's reported numbers, printed beside ours in the summaries. Reference only: nothing
//! here feeds a run, and no configuration is tuned toward them.

/// Table 3 (10 seeds, mean, std): ((PPO mean, std), (CP-PPO mean, std)).
pub fn table3(env: &str) -> Option<((f64, f64), (f64, f64))> {
    Some(match env {
        "CartPole-v1" => ((500.0, 0.0), (493.7, 19.0)),
        "Pendulum-v1" => ((-474.5, 228.0), (-176.1, 34.1)),
        "Acrobot-v1" => ((-125.1, 125.1), (-123.9, 125.4)),
        "LunarLander-v3" => ((113.7, 92.7), (125.0, 71.0)),
        "BipedalWalker-v3" => ((171.0, 132.7), (170.6, 104.5)),
        _ => return None,
    })
}

/// Table 4 (Pendulum-v1, 5 seeds, mean, std), by variant key of [`super::plan`].
pub fn table4(variant: &str) -> Option<(f64, f64)> {
    Some(match variant {
        "v1-vanilla" => (-408.6, 225.6),
        "v2-high-entropy" => (-194.8, 26.0),
        "v3-uncertainty-only" => (-205.2, 33.1),
        "v4-no-adaptive" => (-287.3, 59.7),
        "v5-full" => (-212.3, 32.3),
        _ => return None,
    })
}

/// Tables 3 and 5, section 5.5.2: the paper reports empirical coverage equal to the target
/// 1 - alpha for every environment, alpha and N_cal, without saying which coverage it measured.
pub fn reported_coverage(alpha: f64) -> f64 {
    1.0 - alpha
}

/// Section 5.7: "approximately 20% wall-clock overhead".
pub const OVERHEAD_RATIO: f64 = 1.2;
