from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.calibration_view import CalibrationView


T = TypeVar("T", bound="CalibrationList")


@_attrs_define
class CalibrationList:
    """
    Attributes:
        job_id (int):
        calibrations (list[CalibrationView]): Newest first.
    """

    job_id: int
    calibrations: list[CalibrationView]
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        job_id = self.job_id

        calibrations = []
        for calibrations_item_data in self.calibrations:
            calibrations_item = calibrations_item_data.to_dict()
            calibrations.append(calibrations_item)

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "job_id": job_id,
                "calibrations": calibrations,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.calibration_view import CalibrationView

        d = dict(src_dict)
        job_id = d.pop("job_id")

        calibrations = []
        _calibrations = d.pop("calibrations")
        for calibrations_item_data in _calibrations:
            calibrations_item = CalibrationView.from_dict(calibrations_item_data)

            calibrations.append(calibrations_item)

        calibration_list = cls(
            job_id=job_id,
            calibrations=calibrations,
        )

        calibration_list.additional_properties = d
        return calibration_list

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
