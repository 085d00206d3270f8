from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

T = TypeVar("T", bound="CertifiedLevel")


@_attrs_define
class CertifiedLevel:
    """A certification read at one miscoverage rate: q-hat and the measured test coverage.

    Attributes:
        alpha (float):
        n (int): Calibration episodes.
        test_n (int): Test episodes.
        q_hat (float | None | Unset): The k-th smallest calibration score, k = ceil((1 - alpha)(n + 1)); None when k > n
            (too
            few episodes for this alpha: only the whole line is certain).
        test_coverage (float | None | Unset): Fraction of the test states whose G fell in their interval (None without
            test episodes).
        test_coverage_low (float | None | Unset): 95% Clopper-Pearson interval of the test coverage.
        test_coverage_high (float | None | Unset):
        median_width (float | None | Unset): Median interval width 2 q sigma(s) over the test states.
        coverage_at_95_confidence (float | None | Unset): The guarantee given this calibration, not only on average over
            calibrations: with
            probability 0.95 over the draw of the n calibration episodes, the coverage of this
            interval is at least this (the 5% quantile of Beta(k, n + 1 - k), which the coverage
            given the calibration follows); None when q-hat is infinite (the coverage is 1).
        continuation_tail (float | None | Unset): What the targets leave out: each G is the return-to-go continued for
            the horizon H at
            which gamma^H first falls below 1e-4, so the rewards after it are cut, and they add at
            most gamma^H max|r| / (1 - gamma), max|r| the largest reward magnitude the
            certification saw (an estimate: a larger reward it never saw is not bounded). When it
            is not small beside the interval's width, the cut matters.
            None for certifications stored before the rewards' magnitude was kept.
    """

    alpha: float
    n: int
    test_n: int
    q_hat: float | None | Unset = UNSET
    test_coverage: float | None | Unset = UNSET
    test_coverage_low: float | None | Unset = UNSET
    test_coverage_high: float | None | Unset = UNSET
    median_width: float | None | Unset = UNSET
    coverage_at_95_confidence: float | None | Unset = UNSET
    continuation_tail: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        alpha = self.alpha

        n = self.n

        test_n = self.test_n

        q_hat: float | None | Unset
        if isinstance(self.q_hat, Unset):
            q_hat = UNSET
        else:
            q_hat = self.q_hat

        test_coverage: float | None | Unset
        if isinstance(self.test_coverage, Unset):
            test_coverage = UNSET
        else:
            test_coverage = self.test_coverage

        test_coverage_low: float | None | Unset
        if isinstance(self.test_coverage_low, Unset):
            test_coverage_low = UNSET
        else:
            test_coverage_low = self.test_coverage_low

        test_coverage_high: float | None | Unset
        if isinstance(self.test_coverage_high, Unset):
            test_coverage_high = UNSET
        else:
            test_coverage_high = self.test_coverage_high

        median_width: float | None | Unset
        if isinstance(self.median_width, Unset):
            median_width = UNSET
        else:
            median_width = self.median_width

        coverage_at_95_confidence: float | None | Unset
        if isinstance(self.coverage_at_95_confidence, Unset):
            coverage_at_95_confidence = UNSET
        else:
            coverage_at_95_confidence = self.coverage_at_95_confidence

        continuation_tail: float | None | Unset
        if isinstance(self.continuation_tail, Unset):
            continuation_tail = UNSET
        else:
            continuation_tail = self.continuation_tail

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "alpha": alpha,
                "n": n,
                "test_n": test_n,
            }
        )
        if q_hat is not UNSET:
            field_dict["q_hat"] = q_hat
        if test_coverage is not UNSET:
            field_dict["test_coverage"] = test_coverage
        if test_coverage_low is not UNSET:
            field_dict["test_coverage_low"] = test_coverage_low
        if test_coverage_high is not UNSET:
            field_dict["test_coverage_high"] = test_coverage_high
        if median_width is not UNSET:
            field_dict["median_width"] = median_width
        if coverage_at_95_confidence is not UNSET:
            field_dict["coverage_at_95_confidence"] = coverage_at_95_confidence
        if continuation_tail is not UNSET:
            field_dict["continuation_tail"] = continuation_tail

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        alpha = d.pop("alpha")

        n = d.pop("n")

        test_n = d.pop("test_n")

        def _parse_q_hat(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        q_hat = _parse_q_hat(d.pop("q_hat", UNSET))

        def _parse_test_coverage(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        test_coverage = _parse_test_coverage(d.pop("test_coverage", UNSET))

        def _parse_test_coverage_low(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        test_coverage_low = _parse_test_coverage_low(d.pop("test_coverage_low", UNSET))

        def _parse_test_coverage_high(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        test_coverage_high = _parse_test_coverage_high(
            d.pop("test_coverage_high", UNSET)
        )

        def _parse_median_width(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        median_width = _parse_median_width(d.pop("median_width", UNSET))

        def _parse_coverage_at_95_confidence(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_at_95_confidence = _parse_coverage_at_95_confidence(
            d.pop("coverage_at_95_confidence", UNSET)
        )

        def _parse_continuation_tail(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        continuation_tail = _parse_continuation_tail(d.pop("continuation_tail", UNSET))

        certified_level = cls(
            alpha=alpha,
            n=n,
            test_n=test_n,
            q_hat=q_hat,
            test_coverage=test_coverage,
            test_coverage_low=test_coverage_low,
            test_coverage_high=test_coverage_high,
            median_width=median_width,
            coverage_at_95_confidence=coverage_at_95_confidence,
            continuation_tail=continuation_tail,
        )

        certified_level.additional_properties = d
        return certified_level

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
