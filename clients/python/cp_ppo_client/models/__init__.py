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
from .env_kind import EnvKind
from .episode_resume import EpisodeResume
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
from .register_env import RegisterEnv
from .registration import Registration
from .status_event import StatusEvent
from .train_config import TrainConfig
from .train_config_env_options import TrainConfigEnvOptions
from .train_result import TrainResult
from .wire_space_type_0 import WireSpaceType0
from .wire_space_type_0_type import WireSpaceType0Type
from .wire_space_type_1 import WireSpaceType1
from .wire_space_type_1_type import WireSpaceType1Type
from .wire_space_type_2 import WireSpaceType2
from .wire_space_type_2_type import WireSpaceType2Type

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
    "EnvKind",
    "EpisodeResume",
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
    "RegisterEnv",
    "Registration",
    "StatusEvent",
    "TrainConfig",
    "TrainConfigEnvOptions",
    "TrainResult",
    "WireSpaceType0",
    "WireSpaceType0Type",
    "WireSpaceType1",
    "WireSpaceType1Type",
    "WireSpaceType2",
    "WireSpaceType2Type",
)
