from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.monitoring import Monitoring


T = TypeVar("T", bound="ModelVersion")


@_attrs_define
class ModelVersion:
    """
    Attributes:
        version (int):
        job_id (int):
        checkpoint (int):
        created_at (str):
        aliases (list[str]): The aliases that point at it.
        calibration_id (int | None | Unset): The certified calibration its intervals are served from (the newest of its
            checkpoint); None while it has none. Given by `GET /models/{name}` only.
        monitoring (Monitoring | None | Unset):
    """

    version: int
    job_id: int
    checkpoint: int
    created_at: str
    aliases: list[str]
    calibration_id: int | None | Unset = UNSET
    monitoring: Monitoring | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.monitoring import Monitoring

        version = self.version

        job_id = self.job_id

        checkpoint = self.checkpoint

        created_at = self.created_at

        aliases = self.aliases

        calibration_id: int | None | Unset
        if isinstance(self.calibration_id, Unset):
            calibration_id = UNSET
        else:
            calibration_id = self.calibration_id

        monitoring: dict[str, Any] | None | Unset
        if isinstance(self.monitoring, Unset):
            monitoring = UNSET
        elif isinstance(self.monitoring, Monitoring):
            monitoring = self.monitoring.to_dict()
        else:
            monitoring = self.monitoring

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "version": version,
                "job_id": job_id,
                "checkpoint": checkpoint,
                "created_at": created_at,
                "aliases": aliases,
            }
        )
        if calibration_id is not UNSET:
            field_dict["calibration_id"] = calibration_id
        if monitoring is not UNSET:
            field_dict["monitoring"] = monitoring

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.monitoring import Monitoring

        d = dict(src_dict)
        version = d.pop("version")

        job_id = d.pop("job_id")

        checkpoint = d.pop("checkpoint")

        created_at = d.pop("created_at")

        aliases = cast(list[str], d.pop("aliases"))

        def _parse_calibration_id(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        calibration_id = _parse_calibration_id(d.pop("calibration_id", UNSET))

        def _parse_monitoring(data: object) -> Monitoring | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                monitoring_type_0 = Monitoring.from_dict(data)

                return monitoring_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(Monitoring | None | Unset, data)

        monitoring = _parse_monitoring(d.pop("monitoring", UNSET))

        model_version = cls(
            version=version,
            job_id=job_id,
            checkpoint=checkpoint,
            created_at=created_at,
            aliases=aliases,
            calibration_id=calibration_id,
            monitoring=monitoring,
        )

        model_version.additional_properties = d
        return model_version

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
