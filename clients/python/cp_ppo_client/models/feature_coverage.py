from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.coverage_bin import CoverageBin


T = TypeVar("T", bound="FeatureCoverage")


@_attrs_define
class FeatureCoverage:
    """The test coverage by bins of one coordinate of the observation.

    Attributes:
        feature (int): The coordinate's index in the observation as the agent sees it (a Discrete
            observation one-hot).
        bins (list[CoverageBin]):
    """

    feature: int
    bins: list[CoverageBin]
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        feature = self.feature

        bins = []
        for bins_item_data in self.bins:
            bins_item = bins_item_data.to_dict()
            bins.append(bins_item)

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "feature": feature,
                "bins": bins,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.coverage_bin import CoverageBin

        d = dict(src_dict)
        feature = d.pop("feature")

        bins = []
        _bins = d.pop("bins")
        for bins_item_data in _bins:
            bins_item = CoverageBin.from_dict(bins_item_data)

            bins.append(bins_item)

        feature_coverage = cls(
            feature=feature,
            bins=bins,
        )

        feature_coverage.additional_properties = d
        return feature_coverage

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
