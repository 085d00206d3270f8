from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.config_summary_entry_parameters import ConfigSummaryEntryParameters
    from ..models.interval import Interval
    from ..models.rung_outcome import RungOutcome


T = TypeVar("T", bound="ConfigSummaryEntry")


@_attrs_define
class ConfigSummaryEntry:
    """
    Attributes:
        n (int): Runs that finished (succeeded).
        index (int):
        parameters (ConfigSummaryEntryParameters):
        mean (float | None | Unset): Of the final reward, over seeds.
        std (float | None | Unset): Sample standard deviation (None below two runs).
        median (float | None | Unset):
        iqm (Interval | None | Unset):
        last3_mean (float | None | Unset): The mean over seeds of each run's last three evaluations.
        coverage_online (float | None | Unset): Means over seeds.
        coverage_certified (float | None | Unset):
        interval_width (float | None | Unset):
        rungs (list[RungOutcome] | Unset): Its successive halving so far (a sweep with `early_stopping`): each rung
            decided
            while it ran, its mean evaluation reward over seeds there and whether it went on.
        stopped_at (float | None | Unset): The rung, as a fraction of `total_steps`, at which it was cut (its unfinished
            jobs
            cancelled); absent while it goes on.
    """

    n: int
    index: int
    parameters: ConfigSummaryEntryParameters
    mean: float | None | Unset = UNSET
    std: float | None | Unset = UNSET
    median: float | None | Unset = UNSET
    iqm: Interval | None | Unset = UNSET
    last3_mean: float | None | Unset = UNSET
    coverage_online: float | None | Unset = UNSET
    coverage_certified: float | None | Unset = UNSET
    interval_width: float | None | Unset = UNSET
    rungs: list[RungOutcome] | Unset = UNSET
    stopped_at: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.interval import Interval

        n = self.n

        index = self.index

        parameters = self.parameters.to_dict()

        mean: float | None | Unset
        if isinstance(self.mean, Unset):
            mean = UNSET
        else:
            mean = self.mean

        std: float | None | Unset
        if isinstance(self.std, Unset):
            std = UNSET
        else:
            std = self.std

        median: float | None | Unset
        if isinstance(self.median, Unset):
            median = UNSET
        else:
            median = self.median

        iqm: dict[str, Any] | None | Unset
        if isinstance(self.iqm, Unset):
            iqm = UNSET
        elif isinstance(self.iqm, Interval):
            iqm = self.iqm.to_dict()
        else:
            iqm = self.iqm

        last3_mean: float | None | Unset
        if isinstance(self.last3_mean, Unset):
            last3_mean = UNSET
        else:
            last3_mean = self.last3_mean

        coverage_online: float | None | Unset
        if isinstance(self.coverage_online, Unset):
            coverage_online = UNSET
        else:
            coverage_online = self.coverage_online

        coverage_certified: float | None | Unset
        if isinstance(self.coverage_certified, Unset):
            coverage_certified = UNSET
        else:
            coverage_certified = self.coverage_certified

        interval_width: float | None | Unset
        if isinstance(self.interval_width, Unset):
            interval_width = UNSET
        else:
            interval_width = self.interval_width

        rungs: list[dict[str, Any]] | Unset = UNSET
        if not isinstance(self.rungs, Unset):
            rungs = []
            for rungs_item_data in self.rungs:
                rungs_item = rungs_item_data.to_dict()
                rungs.append(rungs_item)

        stopped_at: float | None | Unset
        if isinstance(self.stopped_at, Unset):
            stopped_at = UNSET
        else:
            stopped_at = self.stopped_at

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "n": n,
                "index": index,
                "parameters": parameters,
            }
        )
        if mean is not UNSET:
            field_dict["mean"] = mean
        if std is not UNSET:
            field_dict["std"] = std
        if median is not UNSET:
            field_dict["median"] = median
        if iqm is not UNSET:
            field_dict["iqm"] = iqm
        if last3_mean is not UNSET:
            field_dict["last3_mean"] = last3_mean
        if coverage_online is not UNSET:
            field_dict["coverage_online"] = coverage_online
        if coverage_certified is not UNSET:
            field_dict["coverage_certified"] = coverage_certified
        if interval_width is not UNSET:
            field_dict["interval_width"] = interval_width
        if rungs is not UNSET:
            field_dict["rungs"] = rungs
        if stopped_at is not UNSET:
            field_dict["stopped_at"] = stopped_at

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.config_summary_entry_parameters import (
            ConfigSummaryEntryParameters,
        )
        from ..models.interval import Interval
        from ..models.rung_outcome import RungOutcome

        d = dict(src_dict)
        n = d.pop("n")

        index = d.pop("index")

        parameters = ConfigSummaryEntryParameters.from_dict(d.pop("parameters"))

        def _parse_mean(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        mean = _parse_mean(d.pop("mean", UNSET))

        def _parse_std(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        std = _parse_std(d.pop("std", UNSET))

        def _parse_median(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        median = _parse_median(d.pop("median", UNSET))

        def _parse_iqm(data: object) -> Interval | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                iqm_type_0 = Interval.from_dict(data)

                return iqm_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(Interval | None | Unset, data)

        iqm = _parse_iqm(d.pop("iqm", UNSET))

        def _parse_last3_mean(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        last3_mean = _parse_last3_mean(d.pop("last3_mean", UNSET))

        def _parse_coverage_online(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_online = _parse_coverage_online(d.pop("coverage_online", UNSET))

        def _parse_coverage_certified(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_certified = _parse_coverage_certified(
            d.pop("coverage_certified", UNSET)
        )

        def _parse_interval_width(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        interval_width = _parse_interval_width(d.pop("interval_width", UNSET))

        _rungs = d.pop("rungs", UNSET)
        rungs: list[RungOutcome] | Unset = UNSET
        if _rungs is not UNSET:
            rungs = []
            for rungs_item_data in _rungs:
                rungs_item = RungOutcome.from_dict(rungs_item_data)

                rungs.append(rungs_item)

        def _parse_stopped_at(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        stopped_at = _parse_stopped_at(d.pop("stopped_at", UNSET))

        config_summary_entry = cls(
            n=n,
            index=index,
            parameters=parameters,
            mean=mean,
            std=std,
            median=median,
            iqm=iqm,
            last3_mean=last3_mean,
            coverage_online=coverage_online,
            coverage_certified=coverage_certified,
            interval_width=interval_width,
            rungs=rungs,
            stopped_at=stopped_at,
        )

        config_summary_entry.additional_properties = d
        return config_summary_entry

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
