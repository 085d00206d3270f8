from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.version_calibration import VersionCalibration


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
        certified (list[VersionCalibration]): The certified calibrations its intervals are served from, one per
            certified policy
            (the newest of its checkpoint for each), with how each holds in use. Empty while it
            has none; given by `GET /models/{name}` and by the registration only.
    """

    version: int
    job_id: int
    checkpoint: int
    created_at: str
    aliases: list[str]
    certified: list[VersionCalibration]
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        version = self.version

        job_id = self.job_id

        checkpoint = self.checkpoint

        created_at = self.created_at

        aliases = self.aliases

        certified = []
        for certified_item_data in self.certified:
            certified_item = certified_item_data.to_dict()
            certified.append(certified_item)

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "version": version,
                "job_id": job_id,
                "checkpoint": checkpoint,
                "created_at": created_at,
                "aliases": aliases,
                "certified": certified,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.version_calibration import VersionCalibration

        d = dict(src_dict)
        version = d.pop("version")

        job_id = d.pop("job_id")

        checkpoint = d.pop("checkpoint")

        created_at = d.pop("created_at")

        aliases = cast(list[str], d.pop("aliases"))

        certified = []
        _certified = d.pop("certified")
        for certified_item_data in _certified:
            certified_item = VersionCalibration.from_dict(certified_item_data)

            certified.append(certified_item)

        model_version = cls(
            version=version,
            job_id=job_id,
            checkpoint=checkpoint,
            created_at=created_at,
            aliases=aliases,
            certified=certified,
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
