"""Contains all the data models used in inputs/outputs"""

from .algorithm import Algorithm
from .alias_moved import AliasMoved
from .alias_target import AliasTarget
from .backend_kind import BackendKind
from .baseline_comparisons import BaselineComparisons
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
from .certified_policy import CertifiedPolicy
from .certify_options import CertifyOptions
from .checkpoint_info import CheckpointInfo
from .comparison import Comparison
from .conditional_coverage import ConditionalCoverage
from .config_overrides import ConfigOverrides
from .config_overrides_env_options_type_0 import ConfigOverridesEnvOptionsType0
from .config_summary import ConfigSummary
from .config_summary_entry import ConfigSummaryEntry
from .config_summary_entry_parameters import ConfigSummaryEntryParameters
from .coverage_bin import CoverageBin
from .early_stopping import EarlyStopping
from .env_info import EnvInfo
from .env_info_action_space import EnvInfoActionSpace
from .env_info_observation_space import EnvInfoObservationSpace
from .env_info_options import EnvInfoOptions
from .env_kind import EnvKind
from .episode_resume import EpisodeResume
from .eval_seeds import EvalSeeds
from .family_comparison import FamilyComparison
from .feature_coverage import FeatureCoverage
from .feedback_answer import FeedbackAnswer
from .feedback_item import FeedbackItem
from .feedback_request import FeedbackRequest
from .group_by import GroupBy
from .group_level import GroupLevel
from .groups import Groups
from .health import Health
from .interval import Interval
from .interval_scale_type_0 import IntervalScaleType0
from .interval_scale_type_0_kind import IntervalScaleType0Kind
from .interval_scale_type_1 import IntervalScaleType1
from .interval_scale_type_1_kind import IntervalScaleType1Kind
from .interval_scale_type_2 import IntervalScaleType2
from .interval_scale_type_2_kind import IntervalScaleType2Kind
from .job import Job
from .job_list import JobList
from .job_progress import JobProgress
from .job_status import JobStatus
from .level_interval import LevelInterval
from .list_meta import ListMeta
from .method import Method
from .metric import Metric
from .metric_history import MetricHistory
from .metric_point import MetricPoint
from .model import Model
from .model_alias import ModelAlias
from .model_list import ModelList
from .model_served import ModelServed
from .model_version import ModelVersion
from .monitoring import Monitoring
from .new_model import NewModel
from .new_version import NewVersion
from .online_record import OnlineRecord
from .parameter_type_0 import ParameterType0
from .parameter_type_1 import ParameterType1
from .policy_distribution_type_0 import PolicyDistributionType0
from .policy_distribution_type_1 import PolicyDistributionType1
from .predict_request import PredictRequest
from .predict_response import PredictResponse
from .prediction import Prediction
from .problem import Problem
from .recalibration import Recalibration
from .register_env import RegisterEnv
from .registration import Registration
from .rung_outcome import RungOutcome
from .scale import Scale
from .score_choice import ScoreChoice
from .score_report import ScoreReport
from .status_event import StatusEvent
from .sweep import Sweep
from .sweep_config import SweepConfig
from .sweep_config_parameters import SweepConfigParameters
from .sweep_detail import SweepDetail
from .sweep_list import SweepList
from .sweep_progress import SweepProgress
from .sweep_run import SweepRun
from .sweep_spec import SweepSpec
from .sweep_spec_parameters import SweepSpecParameters
from .sweep_status import SweepStatus
from .sweep_summary import SweepSummary
from .sweep_variant import SweepVariant
from .sweep_variant_fields import SweepVariantFields
from .train_config import TrainConfig
from .train_config_env_options import TrainConfigEnvOptions
from .train_result import TrainResult
from .version_calibration import VersionCalibration
from .wire_space_type_0 import WireSpaceType0
from .wire_space_type_0_type import WireSpaceType0Type
from .wire_space_type_1 import WireSpaceType1
from .wire_space_type_1_type import WireSpaceType1Type
from .wire_space_type_2 import WireSpaceType2
from .wire_space_type_2_type import WireSpaceType2Type

__all__ = (
    "Algorithm",
    "AliasMoved",
    "AliasTarget",
    "BackendKind",
    "BaselineComparisons",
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
    "CertifiedPolicy",
    "CertifyOptions",
    "CheckpointInfo",
    "Comparison",
    "ConditionalCoverage",
    "ConfigOverrides",
    "ConfigOverridesEnvOptionsType0",
    "ConfigSummary",
    "ConfigSummaryEntry",
    "ConfigSummaryEntryParameters",
    "CoverageBin",
    "EarlyStopping",
    "EnvInfo",
    "EnvInfoActionSpace",
    "EnvInfoObservationSpace",
    "EnvInfoOptions",
    "EnvKind",
    "EpisodeResume",
    "EvalSeeds",
    "FamilyComparison",
    "FeatureCoverage",
    "FeedbackAnswer",
    "FeedbackItem",
    "FeedbackRequest",
    "GroupBy",
    "GroupLevel",
    "Groups",
    "Health",
    "Interval",
    "IntervalScaleType0",
    "IntervalScaleType0Kind",
    "IntervalScaleType1",
    "IntervalScaleType1Kind",
    "IntervalScaleType2",
    "IntervalScaleType2Kind",
    "Job",
    "JobList",
    "JobProgress",
    "JobStatus",
    "LevelInterval",
    "ListMeta",
    "Method",
    "Metric",
    "MetricHistory",
    "MetricPoint",
    "Model",
    "ModelAlias",
    "ModelList",
    "ModelServed",
    "ModelVersion",
    "Monitoring",
    "NewModel",
    "NewVersion",
    "OnlineRecord",
    "ParameterType0",
    "ParameterType1",
    "PolicyDistributionType0",
    "PolicyDistributionType1",
    "PredictRequest",
    "PredictResponse",
    "Prediction",
    "Problem",
    "Recalibration",
    "RegisterEnv",
    "Registration",
    "RungOutcome",
    "Scale",
    "ScoreChoice",
    "ScoreReport",
    "StatusEvent",
    "Sweep",
    "SweepConfig",
    "SweepConfigParameters",
    "SweepDetail",
    "SweepList",
    "SweepProgress",
    "SweepRun",
    "SweepSpec",
    "SweepSpecParameters",
    "SweepStatus",
    "SweepSummary",
    "SweepVariant",
    "SweepVariantFields",
    "TrainConfig",
    "TrainConfigEnvOptions",
    "TrainResult",
    "VersionCalibration",
    "WireSpaceType0",
    "WireSpaceType0Type",
    "WireSpaceType1",
    "WireSpaceType1Type",
    "WireSpaceType2",
    "WireSpaceType2Type",
)
