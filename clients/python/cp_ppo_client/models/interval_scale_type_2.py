from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.interval_scale_type_2_kind import IntervalScaleType2Kind

T = TypeVar("T", bound="IntervalScaleType2")


@_attrs_define
class IntervalScaleType2:
    """
    Attributes:
        intercept (float):
        slope (float):
        kind (IntervalScaleType2Kind):
    """

    intercept: float
    slope: float
    kind: IntervalScaleType2Kind
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        intercept = self.intercept

        slope = self.slope

        kind = self.kind.value

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "intercept": intercept,
                "slope": slope,
                "kind": kind,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        intercept = d.pop("intercept")

        slope = d.pop("slope")

        kind = IntervalScaleType2Kind(d.pop("kind"))

        interval_scale_type_2 = cls(
            intercept=intercept,
            slope=slope,
            kind=kind,
        )

        interval_scale_type_2.additional_properties = d
        return interval_scale_type_2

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
