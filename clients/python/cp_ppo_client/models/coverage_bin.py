from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

T = TypeVar("T", bound="CoverageBin")


@_attrs_define
class CoverageBin:
    """The test coverage within one bin of the test states.

    Attributes:
        low (float): The binned quantity's smallest and largest value in the bin.
        high (float):
        n (int): Test states in the bin.
        coverage (float):
        coverage_low (float): 95% Clopper-Pearson interval of the bin's coverage.
        coverage_high (float):
    """

    low: float
    high: float
    n: int
    coverage: float
    coverage_low: float
    coverage_high: float
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        low = self.low

        high = self.high

        n = self.n

        coverage = self.coverage

        coverage_low = self.coverage_low

        coverage_high = self.coverage_high

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "low": low,
                "high": high,
                "n": n,
                "coverage": coverage,
                "coverage_low": coverage_low,
                "coverage_high": coverage_high,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        low = d.pop("low")

        high = d.pop("high")

        n = d.pop("n")

        coverage = d.pop("coverage")

        coverage_low = d.pop("coverage_low")

        coverage_high = d.pop("coverage_high")

        coverage_bin = cls(
            low=low,
            high=high,
            n=n,
            coverage=coverage,
            coverage_low=coverage_low,
            coverage_high=coverage_high,
        )

        coverage_bin.additional_properties = d
        return coverage_bin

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
