"""Contains all the data models used in inputs/outputs"""

from .algorithm import Algorithm
from .backend_kind import BackendKind
from .calibration import Calibration
from .checkpoint_info import CheckpointInfo
from .config_overrides import ConfigOverrides
from .config_overrides_env_options_type_0 import ConfigOverridesEnvOptionsType0
from .env_info import EnvInfo
from .env_info_action_space import EnvInfoActionSpace
from .env_info_observation_space import EnvInfoObservationSpace
from .env_info_options import EnvInfoOptions
from .health import Health
from .job import Job
from .job_list import JobList
from .job_progress import JobProgress
from .job_status import JobStatus
from .list_meta import ListMeta
from .metric_history import MetricHistory
from .metric_point import MetricPoint
from .predict_request import PredictRequest
from .predict_response import PredictResponse
from .prediction import Prediction
from .problem import Problem
from .status_event import StatusEvent
from .train_config import TrainConfig
from .train_config_env_options import TrainConfigEnvOptions
from .train_result import TrainResult

__all__ = (
    "Algorithm",
    "BackendKind",
    "Calibration",
    "CheckpointInfo",
    "ConfigOverrides",
    "ConfigOverridesEnvOptionsType0",
    "EnvInfo",
    "EnvInfoActionSpace",
    "EnvInfoObservationSpace",
    "EnvInfoOptions",
    "Health",
    "Job",
    "JobList",
    "JobProgress",
    "JobStatus",
    "ListMeta",
    "MetricHistory",
    "MetricPoint",
    "PredictRequest",
    "PredictResponse",
    "Prediction",
    "Problem",
    "StatusEvent",
    "TrainConfig",
    "TrainConfigEnvOptions",
    "TrainResult",
)
