//! Which device a run computes on: the backend its config names, when compiled in.

use burn::tensor::Device;

use super::config::BackendKind;
use super::error::TrainError;

/// The plain (inference) device of a backend; `.autodiff()` of it trains.
pub fn device_for(kind: BackendKind) -> Result<Device, TrainError> {
    match kind {
        #[cfg(feature = "flex")]
        BackendKind::Flex => Ok(Device::flex()),
        #[cfg(feature = "ndarray")]
        #[allow(deprecated)]
        BackendKind::Ndarray => Ok(Device::ndarray()),
        #[allow(unreachable_patterns)]
        other => Err(TrainError::BackendUnavailable(other)),
    }
}
