from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.calibration import Calibration
from ..models.calibration_set import CalibrationSet
from ..types import UNSET, Unset

T = TypeVar("T", bound="CalibrationReport")


@_attrs_define
class CalibrationReport:
    """One calibration's online record on a run's stream.

    Attributes:
        rollouts (int): Rollouts counted.
        calibration (Calibration): How q-hat follows the stream during training (agent::conformal has each one's
            guarantee).
        calibration_set (CalibrationSet): Which tuples of the stream form the calibration set.
        coverage (float | None | Unset): Coverage over all their tuples, each scored in time order against the q its
            predecessors
            left (the online protocol of Gibbs & Candes: a label is revealed before the next tuple).
        coverage_delayed (float | None | Unset): The same tuples against the q in force when their rollout began: the
            coverage a live
            deployment would see, since a lambda-return is known only at the rollout's end. Equal to
            `coverage` for the window, which moves only between rollouts.
        coverage_median (float | None | Unset): Median and quartiles of the per-rollout coverage (linear interpolation).
        coverage_q25 (float | None | Unset):
        coverage_q75 (float | None | Unset):
        infinite_share (float | None | Unset): Share of their intervals that were infinite.
        width_median (float | None | Unset): Median over rollouts of each rollout's median width; None when it is
            infinite.
        clamp_binds (int | Unset): Steps at which a clamp bound: of the tracked window's factor, or of quantile
            tracking's
            q. The methods' long-run bounds hold only while it is 0.
    """

    rollouts: int
    calibration: Calibration
    calibration_set: CalibrationSet
    coverage: float | None | Unset = UNSET
    coverage_delayed: float | None | Unset = UNSET
    coverage_median: float | None | Unset = UNSET
    coverage_q25: float | None | Unset = UNSET
    coverage_q75: float | None | Unset = UNSET
    infinite_share: float | None | Unset = UNSET
    width_median: float | None | Unset = UNSET
    clamp_binds: int | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        rollouts = self.rollouts

        calibration = self.calibration.value

        calibration_set = self.calibration_set.value

        coverage: float | None | Unset
        if isinstance(self.coverage, Unset):
            coverage = UNSET
        else:
            coverage = self.coverage

        coverage_delayed: float | None | Unset
        if isinstance(self.coverage_delayed, Unset):
            coverage_delayed = UNSET
        else:
            coverage_delayed = self.coverage_delayed

        coverage_median: float | None | Unset
        if isinstance(self.coverage_median, Unset):
            coverage_median = UNSET
        else:
            coverage_median = self.coverage_median

        coverage_q25: float | None | Unset
        if isinstance(self.coverage_q25, Unset):
            coverage_q25 = UNSET
        else:
            coverage_q25 = self.coverage_q25

        coverage_q75: float | None | Unset
        if isinstance(self.coverage_q75, Unset):
            coverage_q75 = UNSET
        else:
            coverage_q75 = self.coverage_q75

        infinite_share: float | None | Unset
        if isinstance(self.infinite_share, Unset):
            infinite_share = UNSET
        else:
            infinite_share = self.infinite_share

        width_median: float | None | Unset
        if isinstance(self.width_median, Unset):
            width_median = UNSET
        else:
            width_median = self.width_median

        clamp_binds = self.clamp_binds

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "rollouts": rollouts,
                "calibration": calibration,
                "calibration_set": calibration_set,
            }
        )
        if coverage is not UNSET:
            field_dict["coverage"] = coverage
        if coverage_delayed is not UNSET:
            field_dict["coverage_delayed"] = coverage_delayed
        if coverage_median is not UNSET:
            field_dict["coverage_median"] = coverage_median
        if coverage_q25 is not UNSET:
            field_dict["coverage_q25"] = coverage_q25
        if coverage_q75 is not UNSET:
            field_dict["coverage_q75"] = coverage_q75
        if infinite_share is not UNSET:
            field_dict["infinite_share"] = infinite_share
        if width_median is not UNSET:
            field_dict["width_median"] = width_median
        if clamp_binds is not UNSET:
            field_dict["clamp_binds"] = clamp_binds

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        rollouts = d.pop("rollouts")

        calibration = Calibration(d.pop("calibration"))

        calibration_set = CalibrationSet(d.pop("calibration_set"))

        def _parse_coverage(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage = _parse_coverage(d.pop("coverage", UNSET))

        def _parse_coverage_delayed(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_delayed = _parse_coverage_delayed(d.pop("coverage_delayed", UNSET))

        def _parse_coverage_median(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_median = _parse_coverage_median(d.pop("coverage_median", UNSET))

        def _parse_coverage_q25(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_q25 = _parse_coverage_q25(d.pop("coverage_q25", UNSET))

        def _parse_coverage_q75(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_q75 = _parse_coverage_q75(d.pop("coverage_q75", UNSET))

        def _parse_infinite_share(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        infinite_share = _parse_infinite_share(d.pop("infinite_share", UNSET))

        def _parse_width_median(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        width_median = _parse_width_median(d.pop("width_median", UNSET))

        clamp_binds = d.pop("clamp_binds", UNSET)

        calibration_report = cls(
            rollouts=rollouts,
            calibration=calibration,
            calibration_set=calibration_set,
            coverage=coverage,
            coverage_delayed=coverage_delayed,
            coverage_median=coverage_median,
            coverage_q25=coverage_q25,
            coverage_q75=coverage_q75,
            infinite_share=infinite_share,
            width_median=width_median,
            clamp_binds=clamp_binds,
        )

        calibration_report.additional_properties = d
        return calibration_report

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
