from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..models.method import Method
from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.config_overrides import ConfigOverrides
    from ..models.early_stopping import EarlyStopping
    from ..models.sweep_spec_parameters import SweepSpecParameters
    from ..models.sweep_variant import SweepVariant


T = TypeVar("T", bound="SweepSpec")


@_attrs_define
class SweepSpec:
    """A sweep as it is posted.

    Attributes:
        name (str): A name for people; not unique.
        base (ConfigOverrides): Every field of [`TrainConfig`] as optional: what a user posts or types. A field not
            given takes the preset of the env and algorithm.
        seeds (list[int]): The seeds every configuration runs on, so that configurations pair by seed.
        variants (list[SweepVariant] | Unset): Named sets of fields, each a configuration of its own (an ablation's
            variants, which
            no grid of single fields gives); the grid of `parameters` is taken within each.
        parameters (SweepSpecParameters | Unset): The fields to vary, each by a list of values or a range, by name of
            the job body's
            fields (`algorithm`, `learning_rate`, `n_cal`...).
        method (Method | Unset):
        configs (int | None | Unset): How many configurations a random sweep draws (random only).
        max_concurrency (int | None | Unset): Most of the sweep's jobs training at once; all of them when left out.
        sampler_seed (int | Unset): Seeds a random sweep's draws (random only).
        early_stopping (EarlyStopping | None | Unset):
    """

    name: str
    base: ConfigOverrides
    seeds: list[int]
    variants: list[SweepVariant] | Unset = UNSET
    parameters: SweepSpecParameters | Unset = UNSET
    method: Method | Unset = UNSET
    configs: int | None | Unset = UNSET
    max_concurrency: int | None | Unset = UNSET
    sampler_seed: int | Unset = UNSET
    early_stopping: EarlyStopping | None | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        from ..models.early_stopping import EarlyStopping

        name = self.name

        base = self.base.to_dict()

        seeds = self.seeds

        variants: list[dict[str, Any]] | Unset = UNSET
        if not isinstance(self.variants, Unset):
            variants = []
            for variants_item_data in self.variants:
                variants_item = variants_item_data.to_dict()
                variants.append(variants_item)

        parameters: dict[str, Any] | Unset = UNSET
        if not isinstance(self.parameters, Unset):
            parameters = self.parameters.to_dict()

        method: str | Unset = UNSET
        if not isinstance(self.method, Unset):
            method = self.method.value

        configs: int | None | Unset
        if isinstance(self.configs, Unset):
            configs = UNSET
        else:
            configs = self.configs

        max_concurrency: int | None | Unset
        if isinstance(self.max_concurrency, Unset):
            max_concurrency = UNSET
        else:
            max_concurrency = self.max_concurrency

        sampler_seed = self.sampler_seed

        early_stopping: dict[str, Any] | None | Unset
        if isinstance(self.early_stopping, Unset):
            early_stopping = UNSET
        elif isinstance(self.early_stopping, EarlyStopping):
            early_stopping = self.early_stopping.to_dict()
        else:
            early_stopping = self.early_stopping

        field_dict: dict[str, Any] = {}

        field_dict.update(
            {
                "name": name,
                "base": base,
                "seeds": seeds,
            }
        )
        if variants is not UNSET:
            field_dict["variants"] = variants
        if parameters is not UNSET:
            field_dict["parameters"] = parameters
        if method is not UNSET:
            field_dict["method"] = method
        if configs is not UNSET:
            field_dict["configs"] = configs
        if max_concurrency is not UNSET:
            field_dict["max_concurrency"] = max_concurrency
        if sampler_seed is not UNSET:
            field_dict["sampler_seed"] = sampler_seed
        if early_stopping is not UNSET:
            field_dict["early_stopping"] = early_stopping

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.config_overrides import ConfigOverrides
        from ..models.early_stopping import EarlyStopping
        from ..models.sweep_spec_parameters import SweepSpecParameters
        from ..models.sweep_variant import SweepVariant

        d = dict(src_dict)
        name = d.pop("name")

        base = ConfigOverrides.from_dict(d.pop("base"))

        seeds = cast(list[int], d.pop("seeds"))

        _variants = d.pop("variants", UNSET)
        variants: list[SweepVariant] | Unset = UNSET
        if _variants is not UNSET:
            variants = []
            for variants_item_data in _variants:
                variants_item = SweepVariant.from_dict(variants_item_data)

                variants.append(variants_item)

        _parameters = d.pop("parameters", UNSET)
        parameters: SweepSpecParameters | Unset
        if isinstance(_parameters, Unset):
            parameters = UNSET
        else:
            parameters = SweepSpecParameters.from_dict(_parameters)

        _method = d.pop("method", UNSET)
        method: Method | Unset
        if isinstance(_method, Unset):
            method = UNSET
        else:
            method = Method(_method)

        def _parse_configs(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        configs = _parse_configs(d.pop("configs", UNSET))

        def _parse_max_concurrency(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        max_concurrency = _parse_max_concurrency(d.pop("max_concurrency", UNSET))

        sampler_seed = d.pop("sampler_seed", UNSET)

        def _parse_early_stopping(data: object) -> EarlyStopping | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                early_stopping_type_0 = EarlyStopping.from_dict(data)

                return early_stopping_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(EarlyStopping | None | Unset, data)

        early_stopping = _parse_early_stopping(d.pop("early_stopping", UNSET))

        sweep_spec = cls(
            name=name,
            base=base,
            seeds=seeds,
            variants=variants,
            parameters=parameters,
            method=method,
            configs=configs,
            max_concurrency=max_concurrency,
            sampler_seed=sampler_seed,
            early_stopping=early_stopping,
        )

        return sweep_spec
