from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.scale import Scale
from ..types import UNSET, Unset

T = TypeVar("T", bound="ParameterType1")


@_attrs_define
class ParameterType1:
    """A number in [min, max], drawn uniformly on the scale (random sweeps only); a count
    field's draw is rounded to the nearest integer.

        Attributes:
            min_ (float):
            max_ (float):
            scale (Scale | Unset):
    """

    min_: float
    max_: float
    scale: Scale | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        min_ = self.min_

        max_ = self.max_

        scale: str | Unset = UNSET
        if not isinstance(self.scale, Unset):
            scale = self.scale.value

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "min": min_,
                "max": max_,
            }
        )
        if scale is not UNSET:
            field_dict["scale"] = scale

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        min_ = d.pop("min")

        max_ = d.pop("max")

        _scale = d.pop("scale", UNSET)
        scale: Scale | Unset
        if isinstance(_scale, Unset):
            scale = UNSET
        else:
            scale = Scale(_scale)

        parameter_type_1 = cls(
            min_=min_,
            max_=max_,
            scale=scale,
        )

        parameter_type_1.additional_properties = d
        return parameter_type_1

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
