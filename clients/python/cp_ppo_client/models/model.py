from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.model_alias import ModelAlias
    from ..models.model_version import ModelVersion


T = TypeVar("T", bound="Model")


@_attrs_define
class Model:
    """
    Attributes:
        name (str):
        created_at (str):
        versions (list[ModelVersion]): Oldest first.
        aliases (list[ModelAlias]): By name.
        alarm (bool): Whether the monitoring of a calibration that serves one of its versions has raised its
            alarm (see each version's `certified[].monitoring`): in the list too, so that a
            dashboard marks every drifted model without reading each.
        description (None | str | Unset):
    """

    name: str
    created_at: str
    versions: list[ModelVersion]
    aliases: list[ModelAlias]
    alarm: bool
    description: None | str | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        name = self.name

        created_at = self.created_at

        versions = []
        for versions_item_data in self.versions:
            versions_item = versions_item_data.to_dict()
            versions.append(versions_item)

        aliases = []
        for aliases_item_data in self.aliases:
            aliases_item = aliases_item_data.to_dict()
            aliases.append(aliases_item)

        alarm = self.alarm

        description: None | str | Unset
        if isinstance(self.description, Unset):
            description = UNSET
        else:
            description = self.description

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "name": name,
                "created_at": created_at,
                "versions": versions,
                "aliases": aliases,
                "alarm": alarm,
            }
        )
        if description is not UNSET:
            field_dict["description"] = description

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.model_alias import ModelAlias
        from ..models.model_version import ModelVersion

        d = dict(src_dict)
        name = d.pop("name")

        created_at = d.pop("created_at")

        versions = []
        _versions = d.pop("versions")
        for versions_item_data in _versions:
            versions_item = ModelVersion.from_dict(versions_item_data)

            versions.append(versions_item)

        aliases = []
        _aliases = d.pop("aliases")
        for aliases_item_data in _aliases:
            aliases_item = ModelAlias.from_dict(aliases_item_data)

            aliases.append(aliases_item)

        alarm = d.pop("alarm")

        def _parse_description(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        description = _parse_description(d.pop("description", UNSET))

        model = cls(
            name=name,
            created_at=created_at,
            versions=versions,
            aliases=aliases,
            alarm=alarm,
            description=description,
        )

        model.additional_properties = d
        return model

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
