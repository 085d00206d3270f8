from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.sweep_config_parameters import SweepConfigParameters
    from ..models.sweep_run import SweepRun


T = TypeVar("T", bound="SweepConfig")


@_attrs_define
class SweepConfig:
    """One configuration of a sweep: the parameters' values it takes and its jobs, one per seed.

    Attributes:
        index (int): Its index, as `compare` takes it.
        parameters (SweepConfigParameters): The values of the spec's parameters in this configuration.
        jobs (list[SweepRun]):
    """

    index: int
    parameters: SweepConfigParameters
    jobs: list[SweepRun]
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        index = self.index

        parameters = self.parameters.to_dict()

        jobs = []
        for jobs_item_data in self.jobs:
            jobs_item = jobs_item_data.to_dict()
            jobs.append(jobs_item)

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "index": index,
                "parameters": parameters,
                "jobs": jobs,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.sweep_config_parameters import SweepConfigParameters
        from ..models.sweep_run import SweepRun

        d = dict(src_dict)
        index = d.pop("index")

        parameters = SweepConfigParameters.from_dict(d.pop("parameters"))

        jobs = []
        _jobs = d.pop("jobs")
        for jobs_item_data in _jobs:
            jobs_item = SweepRun.from_dict(jobs_item_data)

            jobs.append(jobs_item)

        sweep_config = cls(
            index=index,
            parameters=parameters,
            jobs=jobs,
        )

        sweep_config.additional_properties = d
        return sweep_config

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
