from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.calibration_kind import CalibrationKind
from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.group_level import GroupLevel


T = TypeVar("T", bound="CalibrationUsed")


@_attrs_define
class CalibrationUsed:
    """The calibration behind a response's intervals.

    Attributes:
        kind (CalibrationKind): Which calibration built the intervals of a response.
        alpha (float): The miscoverage rate the intervals target (coverage 1 - alpha).
        q_hat (float | None | Unset): The conformal quantile of the intervals; None without (finite) intervals.
        n (int | None | Unset): Calibration points: certified episodes, or the training window's tuples.
        calibration_id (int | None | Unset): The certified calibration (`GET /jobs/{id}/calibrations`).
        test_coverage (float | None | Unset): Coverage measured on the certification's held-out test episodes, with its
            95%
            Clopper-Pearson interval (certified only).
        test_coverage_low (float | None | Unset):
        test_coverage_high (float | None | Unset):
        coverage_at_95_confidence (float | None | Unset): With probability 0.95 over the draw of the calibration
            episodes, the interval's
            coverage is at least this (certified only; see `CertifiedLevel`).
        groups (list[GroupLevel] | None | Unset): A Mondrian certification's groups at this alpha, each with its own
            q-hat, n and test
            coverage; a prediction's `group` names its own. `q_hat` is then None: no one q-hat
            builds every interval.
        continuation_tail (float | None | Unset): At most what the certification's targets left out past their horizon
            (certified only;
            see `CertifiedLevel`): beside the interval's width, whether the cut matters.
    """

    kind: CalibrationKind
    alpha: float
    q_hat: float | None | Unset = UNSET
    n: int | None | Unset = UNSET
    calibration_id: int | None | Unset = UNSET
    test_coverage: float | None | Unset = UNSET
    test_coverage_low: float | None | Unset = UNSET
    test_coverage_high: float | None | Unset = UNSET
    coverage_at_95_confidence: float | None | Unset = UNSET
    groups: list[GroupLevel] | None | Unset = UNSET
    continuation_tail: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        kind = self.kind.value

        alpha = self.alpha

        q_hat: float | None | Unset
        if isinstance(self.q_hat, Unset):
            q_hat = UNSET
        else:
            q_hat = self.q_hat

        n: int | None | Unset
        if isinstance(self.n, Unset):
            n = UNSET
        else:
            n = self.n

        calibration_id: int | None | Unset
        if isinstance(self.calibration_id, Unset):
            calibration_id = UNSET
        else:
            calibration_id = self.calibration_id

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

        coverage_at_95_confidence: float | None | Unset
        if isinstance(self.coverage_at_95_confidence, Unset):
            coverage_at_95_confidence = UNSET
        else:
            coverage_at_95_confidence = self.coverage_at_95_confidence

        groups: list[dict[str, Any]] | None | Unset
        if isinstance(self.groups, Unset):
            groups = UNSET
        elif isinstance(self.groups, list):
            groups = []
            for groups_type_0_item_data in self.groups:
                groups_type_0_item = groups_type_0_item_data.to_dict()
                groups.append(groups_type_0_item)

        else:
            groups = self.groups

        continuation_tail: float | None | Unset
        if isinstance(self.continuation_tail, Unset):
            continuation_tail = UNSET
        else:
            continuation_tail = self.continuation_tail

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "kind": kind,
                "alpha": alpha,
            }
        )
        if q_hat is not UNSET:
            field_dict["q_hat"] = q_hat
        if n is not UNSET:
            field_dict["n"] = n
        if calibration_id is not UNSET:
            field_dict["calibration_id"] = calibration_id
        if test_coverage is not UNSET:
            field_dict["test_coverage"] = test_coverage
        if test_coverage_low is not UNSET:
            field_dict["test_coverage_low"] = test_coverage_low
        if test_coverage_high is not UNSET:
            field_dict["test_coverage_high"] = test_coverage_high
        if coverage_at_95_confidence is not UNSET:
            field_dict["coverage_at_95_confidence"] = coverage_at_95_confidence
        if groups is not UNSET:
            field_dict["groups"] = groups
        if continuation_tail is not UNSET:
            field_dict["continuation_tail"] = continuation_tail

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.group_level import GroupLevel

        d = dict(src_dict)
        kind = CalibrationKind(d.pop("kind"))

        alpha = d.pop("alpha")

        def _parse_q_hat(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        q_hat = _parse_q_hat(d.pop("q_hat", UNSET))

        def _parse_n(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        n = _parse_n(d.pop("n", UNSET))

        def _parse_calibration_id(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        calibration_id = _parse_calibration_id(d.pop("calibration_id", UNSET))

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

        def _parse_coverage_at_95_confidence(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_at_95_confidence = _parse_coverage_at_95_confidence(
            d.pop("coverage_at_95_confidence", UNSET)
        )

        def _parse_groups(data: object) -> list[GroupLevel] | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, list):
                    raise TypeError()
                groups_type_0 = []
                _groups_type_0 = data
                for groups_type_0_item_data in _groups_type_0:
                    groups_type_0_item = GroupLevel.from_dict(groups_type_0_item_data)

                    groups_type_0.append(groups_type_0_item)

                return groups_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(list[GroupLevel] | None | Unset, data)

        groups = _parse_groups(d.pop("groups", UNSET))

        def _parse_continuation_tail(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        continuation_tail = _parse_continuation_tail(d.pop("continuation_tail", UNSET))

        calibration_used = cls(
            kind=kind,
            alpha=alpha,
            q_hat=q_hat,
            n=n,
            calibration_id=calibration_id,
            test_coverage=test_coverage,
            test_coverage_low=test_coverage_low,
            test_coverage_high=test_coverage_high,
            coverage_at_95_confidence=coverage_at_95_confidence,
            groups=groups,
            continuation_tail=continuation_tail,
        )

        calibration_used.additional_properties = d
        return calibration_used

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
