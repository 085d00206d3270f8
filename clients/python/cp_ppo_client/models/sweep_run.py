from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.job_status import JobStatus
from ..types import UNSET, Unset

T = TypeVar("T", bound="SweepRun")


@_attrs_define
class SweepRun:
    """One job of a sweep.

    Attributes:
        job_id (int):
        seed (int):
        status (JobStatus): The lifecycle of a job: queued -> running -> succeeded | failed | cancelled.
        final_reward (float | None | Unset): The last evaluation's mean return, once it has finished.
    """

    job_id: int
    seed: int
    status: JobStatus
    final_reward: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        job_id = self.job_id

        seed = self.seed

        status = self.status.value

        final_reward: float | None | Unset
        if isinstance(self.final_reward, Unset):
            final_reward = UNSET
        else:
            final_reward = self.final_reward

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "job_id": job_id,
                "seed": seed,
                "status": status,
            }
        )
        if final_reward is not UNSET:
            field_dict["final_reward"] = final_reward

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        job_id = d.pop("job_id")

        seed = d.pop("seed")

        status = JobStatus(d.pop("status"))

        def _parse_final_reward(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        final_reward = _parse_final_reward(d.pop("final_reward", UNSET))

        sweep_run = cls(
            job_id=job_id,
            seed=seed,
            status=status,
            final_reward=final_reward,
        )

        sweep_run.additional_properties = d
        return sweep_run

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
