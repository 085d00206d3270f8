from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

T = TypeVar("T", bound="PolicyDistributionType1")


@_attrs_define
class PolicyDistributionType1:
    """A continuous env: the diagonal Gaussian *before* clipping; the env receives a sample
    clipped to the action bounds (as in training).

        Attributes:
            mean (list[float]):
            std (list[float]):
    """

    mean: list[float]
    std: list[float]
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        mean = self.mean

        std = self.std

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "mean": mean,
                "std": std,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        mean = cast(list[float], d.pop("mean"))

        std = cast(list[float], d.pop("std"))

        policy_distribution_type_1 = cls(
            mean=mean,
            std=std,
        )

        policy_distribution_type_1.additional_properties = d
        return policy_distribution_type_1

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
