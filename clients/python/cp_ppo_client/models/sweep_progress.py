from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

T = TypeVar("T", bound="SweepProgress")


@_attrs_define
class SweepProgress:
    """A sweep's jobs by status.

    Attributes:
        configs (int):
        jobs (int):
        queued (int):
        running (int):
        succeeded (int):
        failed (int):
        cancelled (int): Cancelled jobs, those that successive halving stopped included.
        stopped_early (int): Of the cancelled, the jobs of configurations that successive halving cut.
        fraction (float): Ended jobs over all, in [0, 1].
    """

    configs: int
    jobs: int
    queued: int
    running: int
    succeeded: int
    failed: int
    cancelled: int
    stopped_early: int
    fraction: float
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        configs = self.configs

        jobs = self.jobs

        queued = self.queued

        running = self.running

        succeeded = self.succeeded

        failed = self.failed

        cancelled = self.cancelled

        stopped_early = self.stopped_early

        fraction = self.fraction

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "configs": configs,
                "jobs": jobs,
                "queued": queued,
                "running": running,
                "succeeded": succeeded,
                "failed": failed,
                "cancelled": cancelled,
                "stopped_early": stopped_early,
                "fraction": fraction,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        configs = d.pop("configs")

        jobs = d.pop("jobs")

        queued = d.pop("queued")

        running = d.pop("running")

        succeeded = d.pop("succeeded")

        failed = d.pop("failed")

        cancelled = d.pop("cancelled")

        stopped_early = d.pop("stopped_early")

        fraction = d.pop("fraction")

        sweep_progress = cls(
            configs=configs,
            jobs=jobs,
            queued=queued,
            running=running,
            succeeded=succeeded,
            failed=failed,
            cancelled=cancelled,
            stopped_early=stopped_early,
            fraction=fraction,
        )

        sweep_progress.additional_properties = d
        return sweep_progress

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
