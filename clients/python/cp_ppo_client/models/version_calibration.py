from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.certified_policy import CertifiedPolicy

if TYPE_CHECKING:
    from ..models.monitoring import Monitoring


T = TypeVar("T", bound="VersionCalibration")


@_attrs_define
class VersionCalibration:
    """The calibration that serves a version's intervals for one policy.

    Attributes:
        policy (CertifiedPolicy): Which policy a certification plays, and so what its interval is for: G(s) when the
            episode
            continues from s under that policy.
        calibration_id (int):
        monitoring (Monitoring): How a certified calibration holds in use: the coverage of the realized returns that
            were
            fed back, and the conformal test martingale over their scores.
    """

    policy: CertifiedPolicy
    calibration_id: int
    monitoring: Monitoring
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        policy = self.policy.value

        calibration_id = self.calibration_id

        monitoring = self.monitoring.to_dict()

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "policy": policy,
                "calibration_id": calibration_id,
                "monitoring": monitoring,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.monitoring import Monitoring

        d = dict(src_dict)
        policy = CertifiedPolicy(d.pop("policy"))

        calibration_id = d.pop("calibration_id")

        monitoring = Monitoring.from_dict(d.pop("monitoring"))

        version_calibration = cls(
            policy=policy,
            calibration_id=calibration_id,
            monitoring=monitoring,
        )

        version_calibration.additional_properties = d
        return version_calibration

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
