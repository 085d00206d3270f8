from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.conditional_coverage import ConditionalCoverage
    from ..models.group_level import GroupLevel
    from ..models.score_report import ScoreReport


T = TypeVar("T", bound="CertificationSummary")


@_attrs_define
class CertificationSummary:
    """A succeeded certification in brief: read at the job's alpha, with its cost.

    Attributes:
        alpha (float):
        n (int): Calibration episodes.
        test_n (int): Test episodes.
        uncertainty_head (bool): sigma(s) from the uncertainty head; false: constant-width intervals (sigma = 1).
        env_steps (int): Env steps played, the continuations past the time limit included.
        seconds (float):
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
        conditional (ConditionalCoverage | None | Unset):
        groups (list[GroupLevel] | None | Unset): A Mondrian certification's groups, each with its own q-hat and test
            coverage (the
            level above is then the one-q-hat reading of the same episodes, for comparison).
        score (None | ScoreReport | Unset):
    """

    alpha: float
    n: int
    test_n: int
    uncertainty_head: bool
    env_steps: int
    seconds: float
    q_hat: float | None | Unset = UNSET
    test_coverage: float | None | Unset = UNSET
    test_coverage_low: float | None | Unset = UNSET
    test_coverage_high: float | None | Unset = UNSET
    median_width: float | None | Unset = UNSET
    coverage_at_95_confidence: float | None | Unset = UNSET
    continuation_tail: float | None | Unset = UNSET
    conditional: ConditionalCoverage | None | Unset = UNSET
    groups: list[GroupLevel] | None | Unset = UNSET
    score: None | ScoreReport | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.conditional_coverage import ConditionalCoverage
        from ..models.score_report import ScoreReport

        alpha = self.alpha

        n = self.n

        test_n = self.test_n

        uncertainty_head = self.uncertainty_head

        env_steps = self.env_steps

        seconds = self.seconds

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

        conditional: dict[str, Any] | None | Unset
        if isinstance(self.conditional, Unset):
            conditional = UNSET
        elif isinstance(self.conditional, ConditionalCoverage):
            conditional = self.conditional.to_dict()
        else:
            conditional = self.conditional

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

        score: dict[str, Any] | None | Unset
        if isinstance(self.score, Unset):
            score = UNSET
        elif isinstance(self.score, ScoreReport):
            score = self.score.to_dict()
        else:
            score = self.score

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "alpha": alpha,
                "n": n,
                "test_n": test_n,
                "uncertainty_head": uncertainty_head,
                "env_steps": env_steps,
                "seconds": seconds,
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
        if conditional is not UNSET:
            field_dict["conditional"] = conditional
        if groups is not UNSET:
            field_dict["groups"] = groups
        if score is not UNSET:
            field_dict["score"] = score

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.conditional_coverage import ConditionalCoverage
        from ..models.group_level import GroupLevel
        from ..models.score_report import ScoreReport

        d = dict(src_dict)
        alpha = d.pop("alpha")

        n = d.pop("n")

        test_n = d.pop("test_n")

        uncertainty_head = d.pop("uncertainty_head")

        env_steps = d.pop("env_steps")

        seconds = d.pop("seconds")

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

        def _parse_conditional(data: object) -> ConditionalCoverage | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                conditional_type_0 = ConditionalCoverage.from_dict(data)

                return conditional_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(ConditionalCoverage | None | Unset, data)

        conditional = _parse_conditional(d.pop("conditional", UNSET))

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

        def _parse_score(data: object) -> None | ScoreReport | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                score_type_0 = ScoreReport.from_dict(data)

                return score_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | ScoreReport | Unset, data)

        score = _parse_score(d.pop("score", UNSET))

        certification_summary = cls(
            alpha=alpha,
            n=n,
            test_n=test_n,
            uncertainty_head=uncertainty_head,
            env_steps=env_steps,
            seconds=seconds,
            q_hat=q_hat,
            test_coverage=test_coverage,
            test_coverage_low=test_coverage_low,
            test_coverage_high=test_coverage_high,
            median_width=median_width,
            coverage_at_95_confidence=coverage_at_95_confidence,
            continuation_tail=continuation_tail,
            conditional=conditional,
            groups=groups,
            score=score,
        )

        certification_summary.additional_properties = d
        return certification_summary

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
