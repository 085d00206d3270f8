from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.coverage_bin import CoverageBin


T = TypeVar("T", bound="ConditionalCoverage")


@_attrs_define
class ConditionalCoverage:
    """Where the marginal guarantee may hide a weak spot: the test coverage by decile of sigma(s)
    and by decile of the state's step in its episode (equal-count bins), and the worst bin.
    Only the marginal coverage is guaranteed; a bin's coverage is a measurement, with its
    interval.

        Attributes:
            alpha (float):
            by_sigma (list[CoverageBin]):
            by_step (list[CoverageBin]):
            worst_by (str): The bin of lowest coverage, of either binning (`by`: "sigma" or "step").
            worst (CoverageBin): The test coverage within one bin of the test states.
    """

    alpha: float
    by_sigma: list[CoverageBin]
    by_step: list[CoverageBin]
    worst_by: str
    worst: CoverageBin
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

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.coverage_bin import CoverageBin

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

        conditional_coverage = cls(
            alpha=alpha,
            by_sigma=by_sigma,
            by_step=by_step,
            worst_by=worst_by,
            worst=worst,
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
