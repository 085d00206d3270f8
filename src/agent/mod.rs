//! The learning algorithm on burn: PPO with Stable-Baselines3 semantics and CP-PPO on the same
//! code path. Knows nothing of HTTP, SQL or tokio.

pub mod adam;
pub mod budget;
pub mod certify;
pub mod checkpoint;
pub mod config;
pub mod conformal;
pub mod device;
pub mod error;
pub mod eval;
pub mod inference;
pub mod learner;
pub mod loss;
pub mod model;
pub mod mondrian;
pub mod monitor;
pub mod rollout;
pub mod score;
pub mod stop;
pub mod tanh;
pub mod trainer;

/// What the unit tests of the agent share.
#[cfg(test)]
pub(crate) mod test_support {
    use burn::tensor::Device;

    /// burn-flex with autodiff, the device the tests train on.
    pub fn autodiff_device() -> Device {
        super::device::device_for(super::config::BackendKind::Flex)
            .expect("flex is a default feature")
            .autodiff()
    }

    /// Asserts `|got - want| <= abs + rel * |want|` elementwise.
    pub fn assert_close(got: &[f32], want: &[f32], abs: f32, rel: f32, what: &str) {
        assert_eq!(got.len(), want.len(), "{what}: lengths");
        for (g, w) in got.iter().zip(want) {
            assert!(
                (g - w).abs() <= abs + rel * w.abs(),
                "{what}: {got:?}\n  vs {want:?}"
            );
        }
    }
}
