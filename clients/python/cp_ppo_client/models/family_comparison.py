from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.metric import Metric
from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.interval import Interval


T = TypeVar("T", bound="FamilyComparison")


@_attrs_define
class FamilyComparison:
    """One configuration against the baseline, among several compared at once.

    Attributes:
        metric (Metric): Which number of a run a comparison is about.
        pairs (int): Seeds both configurations finished.
        config (int): The configuration compared with the baseline.
        difference (Interval | None | Unset):
        t (float | None | Unset): The paired t-test of mean(b - a) = 0: t and its two-sided p.
        p (float | None | Unset):
        probability_of_improvement (Interval | None | Unset):
        p_holm (float | None | Unset): `p` adjusted by Holm's method over the family (every configuration against the
            baseline), which keeps the chance of any false rejection at the level.
    """

    metric: Metric
    pairs: int
    config: int
    difference: Interval | None | Unset = UNSET
    t: float | None | Unset = UNSET
    p: float | None | Unset = UNSET
    probability_of_improvement: Interval | None | Unset = UNSET
    p_holm: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.interval import Interval

        metric = self.metric.value

        pairs = self.pairs

        config = self.config

        difference: dict[str, Any] | None | Unset
        if isinstance(self.difference, Unset):
            difference = UNSET
        elif isinstance(self.difference, Interval):
            difference = self.difference.to_dict()
        else:
            difference = self.difference

        t: float | None | Unset
        if isinstance(self.t, Unset):
            t = UNSET
        else:
            t = self.t

        p: float | None | Unset
        if isinstance(self.p, Unset):
            p = UNSET
        else:
            p = self.p

        probability_of_improvement: dict[str, Any] | None | Unset
        if isinstance(self.probability_of_improvement, Unset):
            probability_of_improvement = UNSET
        elif isinstance(self.probability_of_improvement, Interval):
            probability_of_improvement = self.probability_of_improvement.to_dict()
        else:
            probability_of_improvement = self.probability_of_improvement

        p_holm: float | None | Unset
        if isinstance(self.p_holm, Unset):
            p_holm = UNSET
        else:
            p_holm = self.p_holm

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "metric": metric,
                "pairs": pairs,
                "config": config,
            }
        )
        if difference is not UNSET:
            field_dict["difference"] = difference
        if t is not UNSET:
            field_dict["t"] = t
        if p is not UNSET:
            field_dict["p"] = p
        if probability_of_improvement is not UNSET:
            field_dict["probability_of_improvement"] = probability_of_improvement
        if p_holm is not UNSET:
            field_dict["p_holm"] = p_holm

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.interval import Interval

        d = dict(src_dict)
        metric = Metric(d.pop("metric"))

        pairs = d.pop("pairs")

        config = d.pop("config")

        def _parse_difference(data: object) -> Interval | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                difference_type_0 = Interval.from_dict(data)

                return difference_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(Interval | None | Unset, data)

        difference = _parse_difference(d.pop("difference", UNSET))

        def _parse_t(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        t = _parse_t(d.pop("t", UNSET))

        def _parse_p(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        p = _parse_p(d.pop("p", UNSET))

        def _parse_probability_of_improvement(data: object) -> Interval | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                probability_of_improvement_type_0 = Interval.from_dict(data)

                return probability_of_improvement_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(Interval | None | Unset, data)

        probability_of_improvement = _parse_probability_of_improvement(
            d.pop("probability_of_improvement", UNSET)
        )

        def _parse_p_holm(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        p_holm = _parse_p_holm(d.pop("p_holm", UNSET))

        family_comparison = cls(
            metric=metric,
            pairs=pairs,
            config=config,
            difference=difference,
            t=t,
            p=p,
            probability_of_improvement=probability_of_improvement,
            p_holm=p_holm,
        )

        family_comparison.additional_properties = d
        return family_comparison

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
