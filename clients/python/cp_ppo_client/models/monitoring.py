from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

T = TypeVar("T", bound="Monitoring")


@_attrs_define
class Monitoring:
    """How a certified calibration holds in use: the coverage of the realized returns that were
    fed back, and the conformal test martingale over their scores.

        Attributes:
            calibration_id (int):
            n (int): Realized returns taken.
            alpha (float): The level the coverage is read at (the job's alpha).
            martingale (float): The test martingale's value: 1 at the start, of mean 1 while the realized returns are
                exchangeable with the certification's. It reaches `alarm_level` with probability at
                most 1 / alarm_level, however long it runs.
            alarm_level (float):
            alarm (bool): The martingale has reached `alarm_level`: exchangeability with the certification is
                rejected at level 1 / alarm_level, and the guarantee no longer stands. Certify again
                (`POST /models/{name}/recalibrate`) on the world as it is now.
            coverage (float | None | Unset): The share of realized returns inside the interval at `alpha`, with its 95%
                Clopper-Pearson interval; None before the first feedback.
            coverage_low (float | None | Unset):
            coverage_high (float | None | Unset):
            alarm_at (int | None | Unset): The feedback count at which the alarm was raised.
            updated_at (None | str | Unset):
    """

    calibration_id: int
    n: int
    alpha: float
    martingale: float
    alarm_level: float
    alarm: bool
    coverage: float | None | Unset = UNSET
    coverage_low: float | None | Unset = UNSET
    coverage_high: float | None | Unset = UNSET
    alarm_at: int | None | Unset = UNSET
    updated_at: None | str | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        calibration_id = self.calibration_id

        n = self.n

        alpha = self.alpha

        martingale = self.martingale

        alarm_level = self.alarm_level

        alarm = self.alarm

        coverage: float | None | Unset
        if isinstance(self.coverage, Unset):
            coverage = UNSET
        else:
            coverage = self.coverage

        coverage_low: float | None | Unset
        if isinstance(self.coverage_low, Unset):
            coverage_low = UNSET
        else:
            coverage_low = self.coverage_low

        coverage_high: float | None | Unset
        if isinstance(self.coverage_high, Unset):
            coverage_high = UNSET
        else:
            coverage_high = self.coverage_high

        alarm_at: int | None | Unset
        if isinstance(self.alarm_at, Unset):
            alarm_at = UNSET
        else:
            alarm_at = self.alarm_at

        updated_at: None | str | Unset
        if isinstance(self.updated_at, Unset):
            updated_at = UNSET
        else:
            updated_at = self.updated_at

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "calibration_id": calibration_id,
                "n": n,
                "alpha": alpha,
                "martingale": martingale,
                "alarm_level": alarm_level,
                "alarm": alarm,
            }
        )
        if coverage is not UNSET:
            field_dict["coverage"] = coverage
        if coverage_low is not UNSET:
            field_dict["coverage_low"] = coverage_low
        if coverage_high is not UNSET:
            field_dict["coverage_high"] = coverage_high
        if alarm_at is not UNSET:
            field_dict["alarm_at"] = alarm_at
        if updated_at is not UNSET:
            field_dict["updated_at"] = updated_at

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        calibration_id = d.pop("calibration_id")

        n = d.pop("n")

        alpha = d.pop("alpha")

        martingale = d.pop("martingale")

        alarm_level = d.pop("alarm_level")

        alarm = d.pop("alarm")

        def _parse_coverage(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage = _parse_coverage(d.pop("coverage", UNSET))

        def _parse_coverage_low(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_low = _parse_coverage_low(d.pop("coverage_low", UNSET))

        def _parse_coverage_high(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_high = _parse_coverage_high(d.pop("coverage_high", UNSET))

        def _parse_alarm_at(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        alarm_at = _parse_alarm_at(d.pop("alarm_at", UNSET))

        def _parse_updated_at(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        updated_at = _parse_updated_at(d.pop("updated_at", UNSET))

        monitoring = cls(
            calibration_id=calibration_id,
            n=n,
            alpha=alpha,
            martingale=martingale,
            alarm_level=alarm_level,
            alarm=alarm,
            coverage=coverage,
            coverage_low=coverage_low,
            coverage_high=coverage_high,
            alarm_at=alarm_at,
            updated_at=updated_at,
        )

        monitoring.additional_properties = d
        return monitoring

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
