//! Mondrian certification (Vovk, Lindsay, Nouretdinov and Gammerman 2003; the per-group
//! conformal of MAPIE's users' requests): the states are split into groups by a function of
//! the state alone, here bins of sigma(s), and each group gets its own q-hat from the
//! calibration states in it. Within a group the calibration scores and a new state's score are
//! exchangeable, so the guarantee holds in each group: P(G(s) in interval | s in group g) >=
//! 1 - alpha, where the marginal certification promises it only on average over the groups.
//!
//! The bin edges must not depend on the scores that calibrate, or the groups would be chosen
//! with the labels: they are the sigma quantiles of the first fifth of the calibration episodes
//! (i.i.d. like the rest), which then take no further part; the other four fifths calibrate.

use serde::{Deserialize, Serialize};

use super::certify::{Certification, CertifiedLevel, CertifiedQuantiles, DrawnState};

/// Most bins a Mondrian certification may ask for.
pub const MAX_BINS: usize = 10;

/// What a Mondrian certification groups the states by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Groups {
    pub by: GroupBy,
    /// Equal-count bins, 2 to 10.
    #[schema(minimum = 2, maximum = 10)]
    pub bins: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum GroupBy {
    /// sigma(s), the uncertainty head's output: the groups where the interval is narrow and
    /// where it is wide.
    Sigma,
}

impl Groups {
    pub fn validate(&self, episodes: usize) -> Result<(), String> {
        if !(2..=MAX_BINS).contains(&self.bins) {
            return Err(format!(
                "groups.bins: {} is outside the allowed range [2, {MAX_BINS}]",
                self.bins
            ));
        }
        // Each bin needs calibration states of its own, and the edges some of theirs.
        if episodes < 10 * self.bins {
            return Err(format!(
                "groups: {} bins need at least {} calibration episodes; got {episodes}",
                self.bins,
                10 * self.bins
            ));
        }
        Ok(())
    }

    /// The group key of a drawn state.
    fn key(&self, state: &DrawnState) -> f64 {
        match self.by {
            GroupBy::Sigma => state.sigma,
        }
    }
}

/// A certification's groups, each with its own scores.
#[derive(Debug, Clone, PartialEq)]
pub struct MondrianQuantiles {
    groups: Groups,
    /// bins - 1 ascending edges: group g holds keys in [edges[g - 1], edges[g]).
    edges: Vec<f64>,
    bins: Vec<CertifiedQuantiles>,
}

/// One group read at an alpha.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct GroupLevel {
    pub group: usize,
    /// The group's range of sigma(s): [low, high), unbounded below for the first and above for
    /// the last.
    pub low: Option<f64>,
    pub high: Option<f64>,
    /// The group's own q-hat, n (its calibration states) and test coverage.
    #[serde(flatten)]
    pub level: CertifiedLevel,
}

impl MondrianQuantiles {
    pub fn of(certification: &Certification, groups: Groups) -> MondrianQuantiles {
        let calibration = &certification.calibration;
        let edge_count = calibration.len().div_ceil(5);
        let mut keys: Vec<f64> = calibration[..edge_count]
            .iter()
            .map(|s| groups.key(s))
            .collect();
        keys.sort_by(f64::total_cmp);
        let edges: Vec<f64> = (1..groups.bins)
            .map(|j| keys[j * keys.len() / groups.bins])
            .collect();
        let group_of = |s: &DrawnState| edges.partition_point(|&e| e <= groups.key(s));
        let tail = certification.continuation_tail();
        let bins = (0..groups.bins)
            .map(|g| {
                let pick = |states: &[DrawnState]| -> Vec<DrawnState> {
                    states
                        .iter()
                        .filter(|s| group_of(s) == g)
                        .copied()
                        .collect()
                };
                CertifiedQuantiles::of(
                    &pick(&calibration[edge_count..]),
                    pick(&certification.test),
                    tail,
                )
            })
            .collect();
        MondrianQuantiles {
            groups,
            edges,
            bins,
        }
    }

    /// The group of a state of this sigma.
    pub fn group_of(&self, sigma: f64) -> usize {
        match self.groups.by {
            GroupBy::Sigma => self.edges.partition_point(|&e| e <= sigma),
        }
    }

    pub fn q_hat(&self, group: usize, alpha: f64) -> Option<f64> {
        self.bins[group].q_hat(alpha)
    }

    /// Every group at `alpha`.
    pub fn levels(&self, alpha: f64) -> Vec<GroupLevel> {
        self.bins
            .iter()
            .enumerate()
            .map(|(group, bin)| GroupLevel {
                group,
                low: group.checked_sub(1).map(|g| self.edges[g]),
                high: self.edges.get(group).copied(),
                level: bin.level(alpha),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::certify::{CertifiedPolicy, CertifyOptions};
    use rand::{Rng, SeedableRng};

    /// States whose sigma mis-states the error: the error's scale is sigma^2, so the scores
    /// |G - V| / sigma grow with sigma. One q-hat for all over-covers the narrow states and
    /// under-covers the wide ones; a q-hat per sigma bin covers each.
    fn misstated(n: usize, rng: &mut rand_chacha::ChaCha8Rng) -> Vec<DrawnState> {
        (0..n)
            .map(|step| {
                let sigma = 0.5 + 1.5 * rng.random::<f64>();
                let error = sigma * sigma * (rng.random::<f64>() * 2.0 - 1.0);
                DrawnState {
                    value: 0.0,
                    sigma,
                    target: error,
                    step,
                }
            })
            .collect()
    }

    fn certification(n: usize, test_n: usize, seed: u64) -> Certification {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        Certification {
            options: CertifyOptions {
                episodes: n,
                test_episodes: test_n,
                seed,
                policy: CertifiedPolicy::Sampled,
                groups: None,
                score: crate::agent::score::ScoreChoice::Sigma,
            },
            gamma: 0.99,
            uncertainty_head: true,
            calibration: misstated(n, &mut rng),
            test: misstated(test_n, &mut rng),
            test_observations: Vec::new(),
            env_steps: 0,
            seconds: 0.0,
            env_seconds: 0.0,
            max_abs_reward: None,
        }
    }

    /// On held-out states, each bin's coverage is within the split-conformal bounds of its own
    /// n (pooled over repetitions), where the marginal q-hat leaves the widest bin well short.
    #[test]
    fn each_group_is_covered_where_the_marginal_interval_misses_one() {
        let groups = Groups {
            by: GroupBy::Sigma,
            bins: 4,
        };
        let alpha = 0.1;
        let (mut hits, mut total) = ([0usize; 4], [0usize; 4]);
        let mut marginal_hits = [0usize; 4];
        for seed in 0..40 {
            let cert = certification(1000, 1000, seed);
            let mondrian = MondrianQuantiles::of(&cert, groups);
            let q = cert.quantiles().q_hat(alpha).unwrap();
            for s in &cert.test {
                let g = mondrian.group_of(s.sigma);
                let q_g = mondrian.q_hat(g, alpha).unwrap();
                total[g] += 1;
                hits[g] += usize::from(s.score() <= q_g);
                marginal_hits[g] += usize::from(s.score() <= q);
            }
        }
        for g in 0..4 {
            let coverage = hits[g] as f64 / total[g] as f64;
            // Each bin calibrates on about 200 states: at most 1 - alpha + 1/201, and the
            // pooled test estimate is within a few hundredths.
            assert!(
                (0.885..=0.92).contains(&coverage),
                "bin {g}: {coverage} over {} test states",
                total[g]
            );
        }
        let widest = marginal_hits[3] as f64 / total[3] as f64;
        assert!(
            widest < 0.85,
            "the marginal q-hat under-covers the widest bin: {widest}"
        );
        let narrowest = marginal_hits[0] as f64 / total[0] as f64;
        assert!(
            narrowest > 0.95,
            "and over-covers the narrowest: {narrowest}"
        );
    }

    #[test]
    fn groups_are_sigma_ranges_from_the_first_fifth_of_the_episodes() {
        let cert = certification(500, 100, 3);
        let groups = Groups {
            by: GroupBy::Sigma,
            bins: 5,
        };
        let mondrian = MondrianQuantiles::of(&cert, groups);
        let levels = mondrian.levels(0.1);
        assert_eq!(levels.len(), 5);
        assert_eq!((levels[0].low, levels[4].high), (None, None));
        for pair in levels.windows(2) {
            assert_eq!(pair[0].high, pair[1].low);
            assert!(pair[0].high < pair[1].high || pair[1].high.is_none());
        }
        // The calibrating four fifths: 400 states over the groups.
        assert_eq!(levels.iter().map(|l| l.level.n).sum::<usize>(), 400);
        assert_eq!(mondrian.group_of(0.0), 0);
        assert_eq!(mondrian.group_of(1e9), 4);
        assert!(groups.validate(49).is_err() && groups.validate(50).is_ok());
        assert!(Groups { bins: 11, ..groups }.validate(1000).is_err());
    }
}
