from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar

from attrs import define as _attrs_define

from ..models.group_by import GroupBy

T = TypeVar("T", bound="Groups")


@_attrs_define
class Groups:
    """What a Mondrian certification groups the states by.

    Attributes:
        by (GroupBy):
        bins (int): Equal-count bins, 2 to 10.
    """

    by: GroupBy
    bins: int

    def to_dict(self) -> dict[str, Any]:
        by = self.by.value

        bins = self.bins

        field_dict: dict[str, Any] = {}

        field_dict.update(
            {
                "by": by,
                "bins": bins,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        by = GroupBy(d.pop("by"))

        bins = d.pop("bins")

        groups = cls(
            by=by,
            bins=bins,
        )

        return groups
