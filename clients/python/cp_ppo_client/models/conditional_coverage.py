from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.coverage_bin import CoverageBin
    from ..models.feature_coverage import FeatureCoverage


T = TypeVar("T", bound="ConditionalCoverage")


@_attrs_define
class ConditionalCoverage:
    """Where the marginal guarantee may hide a weak spot: the test coverage by decile of sigma(s),
    by decile of the state's step in its episode and by quintile of each state feature
    (equal-count bins that never split equal values, so a feature of few values gets a bin per
    value), and the worst bin. Only the marginal coverage is guaranteed; a bin's coverage is a
    measurement, with its interval and a test against the target.

        Attributes:
            alpha (float):
            by_sigma (list[CoverageBin]):
            by_step (list[CoverageBin]):
            worst_by (str): The bin of lowest coverage, of any binning (`by`: "sigma", "step" or "feature").
            worst (CoverageBin): The test coverage within one bin of the test states.
            by_feature (list[FeatureCoverage] | Unset): One entry per coordinate of the observation (empty for
                certifications stored before
                their test states' observations were kept).
            worst_feature (int | None | Unset): The worst bin's feature, when it is a feature's.
            undercovered_bins (int | Unset): Bins whose Holm-adjusted p-value is below 0.05: where the coverage is shown to
                fall
                short of 1 - alpha, every bin of the table considered together.
    """

    alpha: float
    by_sigma: list[CoverageBin]
    by_step: list[CoverageBin]
    worst_by: str
    worst: CoverageBin
    by_feature: list[FeatureCoverage] | Unset = UNSET
    worst_feature: int | None | Unset = UNSET
    undercovered_bins: int | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        alpha = self.alpha

        by_sigma = []
        for by_sigma_item_data in self.by_sigma:
            by_sigma_item = by_sigma_item_data.to_dict()
            by_sigma.append(by_sigma_item)

        by_step = []
        for by_step_item_data in self.by_step:
            by_step_item = by_step_item_data.to_dict()
            by_step.append(by_step_item)

        worst_by = self.worst_by

        worst = self.worst.to_dict()

        by_feature: list[dict[str, Any]] | Unset = UNSET
        if not isinstance(self.by_feature, Unset):
            by_feature = []
            for by_feature_item_data in self.by_feature:
                by_feature_item = by_feature_item_data.to_dict()
                by_feature.append(by_feature_item)

        worst_feature: int | None | Unset
        if isinstance(self.worst_feature, Unset):
            worst_feature = UNSET
        else:
            worst_feature = self.worst_feature

        undercovered_bins = self.undercovered_bins

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "alpha": alpha,
                "by_sigma": by_sigma,
                "by_step": by_step,
                "worst_by": worst_by,
                "worst": worst,
            }
        )
        if by_feature is not UNSET:
            field_dict["by_feature"] = by_feature
        if worst_feature is not UNSET:
            field_dict["worst_feature"] = worst_feature
        if undercovered_bins is not UNSET:
            field_dict["undercovered_bins"] = undercovered_bins

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.coverage_bin import CoverageBin
        from ..models.feature_coverage import FeatureCoverage

        d = dict(src_dict)
        alpha = d.pop("alpha")

        by_sigma = []
        _by_sigma = d.pop("by_sigma")
        for by_sigma_item_data in _by_sigma:
            by_sigma_item = CoverageBin.from_dict(by_sigma_item_data)

            by_sigma.append(by_sigma_item)

        by_step = []
        _by_step = d.pop("by_step")
        for by_step_item_data in _by_step:
            by_step_item = CoverageBin.from_dict(by_step_item_data)

            by_step.append(by_step_item)

        worst_by = d.pop("worst_by")

        worst = CoverageBin.from_dict(d.pop("worst"))

        _by_feature = d.pop("by_feature", UNSET)
        by_feature: list[FeatureCoverage] | Unset = UNSET
        if _by_feature is not UNSET:
            by_feature = []
            for by_feature_item_data in _by_feature:
                by_feature_item = FeatureCoverage.from_dict(by_feature_item_data)

                by_feature.append(by_feature_item)

        def _parse_worst_feature(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        worst_feature = _parse_worst_feature(d.pop("worst_feature", UNSET))

        undercovered_bins = d.pop("undercovered_bins", UNSET)

        conditional_coverage = cls(
            alpha=alpha,
            by_sigma=by_sigma,
            by_step=by_step,
            worst_by=worst_by,
            worst=worst,
            by_feature=by_feature,
            worst_feature=worst_feature,
            undercovered_bins=undercovered_bins,
        )

        conditional_coverage.additional_properties = d
        return conditional_coverage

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
