"""Contains all the data models used in inputs/outputs"""

from .algorithm import Algorithm
from .backend_kind import BackendKind
from .calibration import Calibration
from .calibration_kind import CalibrationKind
from .calibration_list import CalibrationList
from .calibration_record import CalibrationRecord
from .calibration_report import CalibrationReport
from .calibration_request import CalibrationRequest
from .calibration_set import CalibrationSet
from .calibration_used import CalibrationUsed
from .calibration_view import CalibrationView
from .certification_summary import CertificationSummary
from .certified_level import CertifiedLevel
from .certify_options import CertifyOptions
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
from .online_record import OnlineRecord
from .policy_distribution_type_0 import PolicyDistributionType0
from .policy_distribution_type_1 import PolicyDistributionType1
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
    "CalibrationKind",
    "CalibrationList",
    "CalibrationRecord",
    "CalibrationReport",
    "CalibrationRequest",
    "CalibrationSet",
    "CalibrationUsed",
    "CalibrationView",
    "CertificationSummary",
    "CertifiedLevel",
    "CertifyOptions",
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
    "OnlineRecord",
    "PolicyDistributionType0",
    "PolicyDistributionType1",
    "PredictRequest",
    "PredictResponse",
    "Prediction",
    "Problem",
    "StatusEvent",
    "TrainConfig",
    "TrainConfigEnvOptions",
    "TrainResult",
)
