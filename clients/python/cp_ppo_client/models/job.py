from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.episode_resume import EpisodeResume
from ..models.job_status import JobStatus
from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.calibration_record import CalibrationRecord
    from ..models.job_progress import JobProgress
    from ..models.metric_point import MetricPoint
    from ..models.train_config import TrainConfig
    from ..models.train_result import TrainResult


T = TypeVar("T", bound="Job")


@_attrs_define
class Job:
    """A job: its resolved configuration, state, progress and results.

    Attributes:
        id (int):
        status (JobStatus): The lifecycle of a job: queued -> running -> succeeded | failed | cancelled.
        env (str):
        algorithm (str):
        config (TrainConfig): A complete, validated training configuration. Names follow Stable-Baselines3.
        progress (JobProgress):
        cancel_requested (bool):
        attempts (int): How many times a worker started the job (more than one after a restart).
        episode_resume (EpisodeResume): How a resumed job continues its episodes.
        created_at (str):
        updated_at (str):
        latest_metrics (MetricPoint | None | Unset):
        result (None | TrainResult | Unset):
        error (None | str | Unset): Why a failed job failed.
        worker (None | str | Unset): The worker that claimed the job's training last, as `host:pid/n` (its process and
            its
            number there; its own certification may run on another); None before any did.
        certification (CalibrationRecord | None | Unset):
        sweep_id (int | None | Unset): The sweep the job is a run of (`GET /sweeps/{id}`).
        started_at (None | str | Unset):
        finished_at (None | str | Unset):
    """

    id: int
    status: JobStatus
    env: str
    algorithm: str
    config: TrainConfig
    progress: JobProgress
    cancel_requested: bool
    attempts: int
    episode_resume: EpisodeResume
    created_at: str
    updated_at: str
    latest_metrics: MetricPoint | None | Unset = UNSET
    result: None | TrainResult | Unset = UNSET
    error: None | str | Unset = UNSET
    worker: None | str | Unset = UNSET
    certification: CalibrationRecord | None | Unset = UNSET
    sweep_id: int | None | Unset = UNSET
    started_at: None | str | Unset = UNSET
    finished_at: None | str | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.calibration_record import CalibrationRecord
        from ..models.metric_point import MetricPoint
        from ..models.train_result import TrainResult

        id = self.id

        status = self.status.value

        env = self.env

        algorithm = self.algorithm

        config = self.config.to_dict()

        progress = self.progress.to_dict()

        cancel_requested = self.cancel_requested

        attempts = self.attempts

        episode_resume = self.episode_resume.value

        created_at = self.created_at

        updated_at = self.updated_at

        latest_metrics: dict[str, Any] | None | Unset
        if isinstance(self.latest_metrics, Unset):
            latest_metrics = UNSET
        elif isinstance(self.latest_metrics, MetricPoint):
            latest_metrics = self.latest_metrics.to_dict()
        else:
            latest_metrics = self.latest_metrics

        result: dict[str, Any] | None | Unset
        if isinstance(self.result, Unset):
            result = UNSET
        elif isinstance(self.result, TrainResult):
            result = self.result.to_dict()
        else:
            result = self.result

        error: None | str | Unset
        if isinstance(self.error, Unset):
            error = UNSET
        else:
            error = self.error

        worker: None | str | Unset
        if isinstance(self.worker, Unset):
            worker = UNSET
        else:
            worker = self.worker

        certification: dict[str, Any] | None | Unset
        if isinstance(self.certification, Unset):
            certification = UNSET
        elif isinstance(self.certification, CalibrationRecord):
            certification = self.certification.to_dict()
        else:
            certification = self.certification

        sweep_id: int | None | Unset
        if isinstance(self.sweep_id, Unset):
            sweep_id = UNSET
        else:
            sweep_id = self.sweep_id

        started_at: None | str | Unset
        if isinstance(self.started_at, Unset):
            started_at = UNSET
        else:
            started_at = self.started_at

        finished_at: None | str | Unset
        if isinstance(self.finished_at, Unset):
            finished_at = UNSET
        else:
            finished_at = self.finished_at

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "id": id,
                "status": status,
                "env": env,
                "algorithm": algorithm,
                "config": config,
                "progress": progress,
                "cancel_requested": cancel_requested,
                "attempts": attempts,
                "episode_resume": episode_resume,
                "created_at": created_at,
                "updated_at": updated_at,
            }
        )
        if latest_metrics is not UNSET:
            field_dict["latest_metrics"] = latest_metrics
        if result is not UNSET:
            field_dict["result"] = result
        if error is not UNSET:
            field_dict["error"] = error
        if worker is not UNSET:
            field_dict["worker"] = worker
        if certification is not UNSET:
            field_dict["certification"] = certification
        if sweep_id is not UNSET:
            field_dict["sweep_id"] = sweep_id
        if started_at is not UNSET:
            field_dict["started_at"] = started_at
        if finished_at is not UNSET:
            field_dict["finished_at"] = finished_at

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.calibration_record import CalibrationRecord
        from ..models.job_progress import JobProgress
        from ..models.metric_point import MetricPoint
        from ..models.train_config import TrainConfig
        from ..models.train_result import TrainResult

        d = dict(src_dict)
        id = d.pop("id")

        status = JobStatus(d.pop("status"))

        env = d.pop("env")

        algorithm = d.pop("algorithm")

        config = TrainConfig.from_dict(d.pop("config"))

        progress = JobProgress.from_dict(d.pop("progress"))

        cancel_requested = d.pop("cancel_requested")

        attempts = d.pop("attempts")

        episode_resume = EpisodeResume(d.pop("episode_resume"))

        created_at = d.pop("created_at")

        updated_at = d.pop("updated_at")

        def _parse_latest_metrics(data: object) -> MetricPoint | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                latest_metrics_type_0 = MetricPoint.from_dict(data)

                return latest_metrics_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(MetricPoint | None | Unset, data)

        latest_metrics = _parse_latest_metrics(d.pop("latest_metrics", UNSET))

        def _parse_result(data: object) -> None | TrainResult | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                result_type_0 = TrainResult.from_dict(data)

                return result_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | TrainResult | Unset, data)

        result = _parse_result(d.pop("result", UNSET))

        def _parse_error(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        error = _parse_error(d.pop("error", UNSET))

        def _parse_worker(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        worker = _parse_worker(d.pop("worker", UNSET))

        def _parse_certification(data: object) -> CalibrationRecord | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                certification_type_0 = CalibrationRecord.from_dict(data)

                return certification_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(CalibrationRecord | None | Unset, data)

        certification = _parse_certification(d.pop("certification", UNSET))

        def _parse_sweep_id(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        sweep_id = _parse_sweep_id(d.pop("sweep_id", UNSET))

        def _parse_started_at(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        started_at = _parse_started_at(d.pop("started_at", UNSET))

        def _parse_finished_at(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        finished_at = _parse_finished_at(d.pop("finished_at", UNSET))

        job = cls(
            id=id,
            status=status,
            env=env,
            algorithm=algorithm,
            config=config,
            progress=progress,
            cancel_requested=cancel_requested,
            attempts=attempts,
            episode_resume=episode_resume,
            created_at=created_at,
            updated_at=updated_at,
            latest_metrics=latest_metrics,
            result=result,
            error=error,
            worker=worker,
            certification=certification,
            sweep_id=sweep_id,
            started_at=started_at,
            finished_at=finished_at,
        )

        job.additional_properties = d
        return job

    @property
    def additional_keys(self) -> list[str]:
        return list(self.additional_properties.keys())

    def __getitem__(self, key: str) -> Any:
        return self.additional_properties[key]

    def __setitem__(self, key: str, value: Any) -> None:
        self.additional_properties[key] = value

    def __delitem__(self, key: str) -> None:
        del self.additional_properties[key]

    def __contains__(self, key: str) -> bool:
        return key in self.additional_properties
