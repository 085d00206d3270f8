from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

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
        p_below_target (float | None | Unset): The exact one-sided binomial p-value of "this bin's coverage is at least
            1 - alpha":
            small when the bin's misses are too many to be chance (None in tables stored before it
            was kept).
        p_below_target_holm (float | None | Unset): That p-value Holm-adjusted over every bin of the table, so that a
            table of many bins
            does not find a weak one by chance alone.
    """

    low: float
    high: float
    n: int
    coverage: float
    coverage_low: float
    coverage_high: float
    p_below_target: float | None | Unset = UNSET
    p_below_target_holm: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        low = self.low

        high = self.high

        n = self.n

        coverage = self.coverage

        coverage_low = self.coverage_low

        coverage_high = self.coverage_high

        p_below_target: float | None | Unset
        if isinstance(self.p_below_target, Unset):
            p_below_target = UNSET
        else:
            p_below_target = self.p_below_target

        p_below_target_holm: float | None | Unset
        if isinstance(self.p_below_target_holm, Unset):
            p_below_target_holm = UNSET
        else:
            p_below_target_holm = self.p_below_target_holm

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
        if p_below_target is not UNSET:
            field_dict["p_below_target"] = p_below_target
        if p_below_target_holm is not UNSET:
            field_dict["p_below_target_holm"] = p_below_target_holm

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

        def _parse_p_below_target(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        p_below_target = _parse_p_below_target(d.pop("p_below_target", UNSET))

        def _parse_p_below_target_holm(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        p_below_target_holm = _parse_p_below_target_holm(
            d.pop("p_below_target_holm", UNSET)
        )

        coverage_bin = cls(
            low=low,
            high=high,
            n=n,
            coverage=coverage,
            coverage_low=coverage_low,
            coverage_high=coverage_high,
            p_below_target=p_below_target,
            p_below_target_holm=p_below_target_holm,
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
