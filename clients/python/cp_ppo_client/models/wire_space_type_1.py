from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.wire_space_type_1_type import WireSpaceType1Type

T = TypeVar("T", bound="WireSpaceType1")


@_attrs_define
class WireSpaceType1:
    """An array of `shape`, bounded per value (bounds may be infinite: JSON has no infinity, so
    an infinite bound is written as the string `"inf"` or `"-inf"`).

        Attributes:
            dtype (str): numpy's dtype name, e.g. `float64`: the precision the env has (values travel as f32).
            shape (list[int]):
            low (list[Any]):
            high (list[Any]):
            type_ (WireSpaceType1Type):
    """

    dtype: str
    shape: list[int]
    low: list[Any]
    high: list[Any]
    type_: WireSpaceType1Type
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        dtype = self.dtype

        shape = self.shape

        low = self.low

        high = self.high

        type_ = self.type_.value

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "dtype": dtype,
                "shape": shape,
                "low": low,
                "high": high,
                "type": type_,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        dtype = d.pop("dtype")

        shape = cast(list[int], d.pop("shape"))

        low = cast(list[Any], d.pop("low"))

        high = cast(list[Any], d.pop("high"))

        type_ = WireSpaceType1Type(d.pop("type"))

        wire_space_type_1 = cls(
            dtype=dtype,
            shape=shape,
            low=low,
            high=high,
            type_=type_,
        )

        wire_space_type_1.additional_properties = d
        return wire_space_type_1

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
