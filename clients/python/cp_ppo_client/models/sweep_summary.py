from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.config_summary_entry import ConfigSummaryEntry


T = TypeVar("T", bound="SweepSummary")


@_attrs_define
class SweepSummary:
    """Each configuration's aggregate over the seeds it finished.

    Attributes:
        sweep_id (int):
        configs (list[ConfigSummaryEntry]):
    """

    sweep_id: int
    configs: list[ConfigSummaryEntry]
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        sweep_id = self.sweep_id

        configs = []
        for configs_item_data in self.configs:
            configs_item = configs_item_data.to_dict()
            configs.append(configs_item)

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "sweep_id": sweep_id,
                "configs": configs,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.config_summary_entry import ConfigSummaryEntry

        d = dict(src_dict)
        sweep_id = d.pop("sweep_id")

        configs = []
        _configs = d.pop("configs")
        for configs_item_data in _configs:
            configs_item = ConfigSummaryEntry.from_dict(configs_item_data)

            configs.append(configs_item)

        sweep_summary = cls(
            sweep_id=sweep_id,
            configs=configs,
        )

        sweep_summary.additional_properties = d
        return sweep_summary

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
