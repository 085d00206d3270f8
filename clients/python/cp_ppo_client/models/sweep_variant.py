from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.sweep_variant_fields import SweepVariantFields


T = TypeVar("T", bound="SweepVariant")


@_attrs_define
class SweepVariant:
    """A named configuration: fields of a job body over the sweep's base.

    Attributes:
        name (str): Unique in its sweep; a configuration's `parameters` name it as `variant`.
        fields (SweepVariantFields): Fields of a job body (`POST /jobs`), over the base.
        label (None | str | Unset): What tables and plots print (the name when left out).
    """

    name: str
    fields: SweepVariantFields
    label: None | str | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        name = self.name

        fields = self.fields.to_dict()

        label: None | str | Unset
        if isinstance(self.label, Unset):
            label = UNSET
        else:
            label = self.label

        field_dict: dict[str, Any] = {}

        field_dict.update(
            {
                "name": name,
                "fields": fields,
            }
        )
        if label is not UNSET:
            field_dict["label"] = label

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.sweep_variant_fields import SweepVariantFields

        d = dict(src_dict)
        name = d.pop("name")

        fields = SweepVariantFields.from_dict(d.pop("fields"))

        def _parse_label(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        label = _parse_label(d.pop("label", UNSET))

        sweep_variant = cls(
            name=name,
            fields=fields,
            label=label,
        )

        return sweep_variant
