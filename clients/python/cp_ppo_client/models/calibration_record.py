from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.certified_policy import CertifiedPolicy
from ..models.job_status import JobStatus
from ..models.score_choice import ScoreChoice
from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.certification_summary import CertificationSummary
    from ..models.groups import Groups


T = TypeVar("T", bound="CalibrationRecord")


@_attrs_define
class CalibrationRecord:
    """A certified calibration of one checkpoint, without its drawn states: the resource of
    `/jobs/{id}/calibrations` and of the stream's `calibration` events.

        Attributes:
            episodes (int): Calibration episodes M_cal (one state each).
            test_episodes (int): Held-out test episodes M_test that measure the coverage.
            seed (int): Seeds every episode's env reset and action draws; any seed, independent of training's.
            id (int):
            job_id (int):
            checkpoint (int): The number of the checkpoint certified.
            status (JobStatus): The lifecycle of a job: queued -> running -> succeeded | failed | cancelled.
            at_job_end (bool): The job's own certification of its final checkpoint, run before the job succeeds (else
                one asked for with `POST /jobs/{id}/calibrations`).
            episodes_done (int): Episodes played so far, of `episodes + test_episodes`.
            attempts (int):
            created_at (str):
            updated_at (str):
            policy (CertifiedPolicy | Unset): Which policy a certification plays, and so what its interval is for: G(s) when
                the episode
                continues from s under that policy.
            groups (Groups | None | Unset):
            score (ScoreChoice | Unset): What a certification request asks for.
            error (None | str | Unset):
            started_at (None | str | Unset):
            finished_at (None | str | Unset):
            certification (CertificationSummary | None | Unset):
    """

    episodes: int
    test_episodes: int
    seed: int
    id: int
    job_id: int
    checkpoint: int
    status: JobStatus
    at_job_end: bool
    episodes_done: int
    attempts: int
    created_at: str
    updated_at: str
    policy: CertifiedPolicy | Unset = UNSET
    groups: Groups | None | Unset = UNSET
    score: ScoreChoice | Unset = UNSET
    error: None | str | Unset = UNSET
    started_at: None | str | Unset = UNSET
    finished_at: None | str | Unset = UNSET
    certification: CertificationSummary | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.certification_summary import CertificationSummary
        from ..models.groups import Groups

        episodes = self.episodes

        test_episodes = self.test_episodes

        seed = self.seed

        id = self.id

        job_id = self.job_id

        checkpoint = self.checkpoint

        status = self.status.value

        at_job_end = self.at_job_end

        episodes_done = self.episodes_done

        attempts = self.attempts

        created_at = self.created_at

        updated_at = self.updated_at

        policy: str | Unset = UNSET
        if not isinstance(self.policy, Unset):
            policy = self.policy.value

        groups: dict[str, Any] | None | Unset
        if isinstance(self.groups, Unset):
            groups = UNSET
        elif isinstance(self.groups, Groups):
            groups = self.groups.to_dict()
        else:
            groups = self.groups

        score: str | Unset = UNSET
        if not isinstance(self.score, Unset):
            score = self.score.value

        error: None | str | Unset
        if isinstance(self.error, Unset):
            error = UNSET
        else:
            error = self.error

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

        certification: dict[str, Any] | None | Unset
        if isinstance(self.certification, Unset):
            certification = UNSET
        elif isinstance(self.certification, CertificationSummary):
            certification = self.certification.to_dict()
        else:
            certification = self.certification

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "episodes": episodes,
                "test_episodes": test_episodes,
                "seed": seed,
                "id": id,
                "job_id": job_id,
                "checkpoint": checkpoint,
                "status": status,
                "at_job_end": at_job_end,
                "episodes_done": episodes_done,
                "attempts": attempts,
                "created_at": created_at,
                "updated_at": updated_at,
            }
        )
        if policy is not UNSET:
            field_dict["policy"] = policy
        if groups is not UNSET:
            field_dict["groups"] = groups
        if score is not UNSET:
            field_dict["score"] = score
        if error is not UNSET:
            field_dict["error"] = error
        if started_at is not UNSET:
            field_dict["started_at"] = started_at
        if finished_at is not UNSET:
            field_dict["finished_at"] = finished_at
        if certification is not UNSET:
            field_dict["certification"] = certification

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.certification_summary import CertificationSummary
        from ..models.groups import Groups

        d = dict(src_dict)
        episodes = d.pop("episodes")

        test_episodes = d.pop("test_episodes")

        seed = d.pop("seed")

        id = d.pop("id")

        job_id = d.pop("job_id")

        checkpoint = d.pop("checkpoint")

        status = JobStatus(d.pop("status"))

        at_job_end = d.pop("at_job_end")

        episodes_done = d.pop("episodes_done")

        attempts = d.pop("attempts")

        created_at = d.pop("created_at")

        updated_at = d.pop("updated_at")

        _policy = d.pop("policy", UNSET)
        policy: CertifiedPolicy | Unset
        if isinstance(_policy, Unset):
            policy = UNSET
        else:
            policy = CertifiedPolicy(_policy)

        def _parse_groups(data: object) -> Groups | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                groups_type_0 = Groups.from_dict(data)

                return groups_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(Groups | None | Unset, data)

        groups = _parse_groups(d.pop("groups", UNSET))

        _score = d.pop("score", UNSET)
        score: ScoreChoice | Unset
        if isinstance(_score, Unset):
            score = UNSET
        else:
            score = ScoreChoice(_score)

        def _parse_error(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        error = _parse_error(d.pop("error", UNSET))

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

        def _parse_certification(data: object) -> CertificationSummary | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                certification_type_0 = CertificationSummary.from_dict(data)

                return certification_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(CertificationSummary | None | Unset, data)

        certification = _parse_certification(d.pop("certification", UNSET))

        calibration_record = cls(
            episodes=episodes,
            test_episodes=test_episodes,
            seed=seed,
            id=id,
            job_id=job_id,
            checkpoint=checkpoint,
            status=status,
            at_job_end=at_job_end,
            episodes_done=episodes_done,
            attempts=attempts,
            created_at=created_at,
            updated_at=updated_at,
            policy=policy,
            groups=groups,
            score=score,
            error=error,
            started_at=started_at,
            finished_at=finished_at,
            certification=certification,
        )

        calibration_record.additional_properties = d
        return calibration_record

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
