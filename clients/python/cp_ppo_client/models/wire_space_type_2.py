from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.wire_space_type_2_type import WireSpaceType2Type

T = TypeVar("T", bound="WireSpaceType2")


@_attrs_define
class WireSpaceType2:
    """A space the service does not support, as the server described it.

    Attributes:
        description (str):
        type_ (WireSpaceType2Type):
    """

    description: str
    type_: WireSpaceType2Type
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        description = self.description

        type_ = self.type_.value

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "description": description,
                "type": type_,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        description = d.pop("description")

        type_ = WireSpaceType2Type(d.pop("type"))

        wire_space_type_2 = cls(
            description=description,
            type_=type_,
        )

        wire_space_type_2.additional_properties = d
        return wire_space_type_2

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
