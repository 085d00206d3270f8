from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.family_comparison import FamilyComparison


T = TypeVar("T", bound="BaselineComparisons")


@_attrs_define
class BaselineComparisons:
    """Every other configuration against a baseline, paired by seed.

    Attributes:
        baseline (int):
        comparisons (list[FamilyComparison]):
    """

    baseline: int
    comparisons: list[FamilyComparison]
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        baseline = self.baseline

        comparisons = []
        for comparisons_item_data in self.comparisons:
            comparisons_item = comparisons_item_data.to_dict()
            comparisons.append(comparisons_item)

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "baseline": baseline,
                "comparisons": comparisons,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.family_comparison import FamilyComparison

        d = dict(src_dict)
        baseline = d.pop("baseline")

        comparisons = []
        _comparisons = d.pop("comparisons")
        for comparisons_item_data in _comparisons:
            comparisons_item = FamilyComparison.from_dict(comparisons_item_data)

            comparisons.append(comparisons_item)

        baseline_comparisons = cls(
            baseline=baseline,
            comparisons=comparisons,
        )

        baseline_comparisons.additional_properties = d
        return baseline_comparisons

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
