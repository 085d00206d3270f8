from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

T = TypeVar("T", bound="TrainResult")


@_attrs_define
class TrainResult:
    """The summary of a finished run (the last line of `cp-ppo train --json`).

    Attributes:
        env (str):
        algorithm (str):
        seed (int):
        total_steps (int):
        episodes (int):
        final_reward (float): The last evaluation's mean return (paper 5.1: "final reported reward").
        final_reward_std (float):
        steps_per_second (float):
        wall_seconds (float):
        coverage_online (float | None | Unset):
        coverage_window (float | None | Unset):
        coverage_eval (float | None | Unset):
        q_hat (float | None | Unset):
        interval_width (float | None | Unset):
    """

    env: str
    algorithm: str
    seed: int
    total_steps: int
    episodes: int
    final_reward: float
    final_reward_std: float
    steps_per_second: float
    wall_seconds: float
    coverage_online: float | None | Unset = UNSET
    coverage_window: float | None | Unset = UNSET
    coverage_eval: float | None | Unset = UNSET
    q_hat: float | None | Unset = UNSET
    interval_width: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        env = self.env

        algorithm = self.algorithm

        seed = self.seed

        total_steps = self.total_steps

        episodes = self.episodes

        final_reward = self.final_reward

        final_reward_std = self.final_reward_std

        steps_per_second = self.steps_per_second

        wall_seconds = self.wall_seconds

        coverage_online: float | None | Unset
        if isinstance(self.coverage_online, Unset):
            coverage_online = UNSET
        else:
            coverage_online = self.coverage_online

        coverage_window: float | None | Unset
        if isinstance(self.coverage_window, Unset):
            coverage_window = UNSET
        else:
            coverage_window = self.coverage_window

        coverage_eval: float | None | Unset
        if isinstance(self.coverage_eval, Unset):
            coverage_eval = UNSET
        else:
            coverage_eval = self.coverage_eval

        q_hat: float | None | Unset
        if isinstance(self.q_hat, Unset):
            q_hat = UNSET
        else:
            q_hat = self.q_hat

        interval_width: float | None | Unset
        if isinstance(self.interval_width, Unset):
            interval_width = UNSET
        else:
            interval_width = self.interval_width

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "env": env,
                "algorithm": algorithm,
                "seed": seed,
                "total_steps": total_steps,
                "episodes": episodes,
                "final_reward": final_reward,
                "final_reward_std": final_reward_std,
                "steps_per_second": steps_per_second,
                "wall_seconds": wall_seconds,
            }
        )
        if coverage_online is not UNSET:
            field_dict["coverage_online"] = coverage_online
        if coverage_window is not UNSET:
            field_dict["coverage_window"] = coverage_window
        if coverage_eval is not UNSET:
            field_dict["coverage_eval"] = coverage_eval
        if q_hat is not UNSET:
            field_dict["q_hat"] = q_hat
        if interval_width is not UNSET:
            field_dict["interval_width"] = interval_width

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        env = d.pop("env")

        algorithm = d.pop("algorithm")

        seed = d.pop("seed")

        total_steps = d.pop("total_steps")

        episodes = d.pop("episodes")

        final_reward = d.pop("final_reward")

        final_reward_std = d.pop("final_reward_std")

        steps_per_second = d.pop("steps_per_second")

        wall_seconds = d.pop("wall_seconds")

        def _parse_coverage_online(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_online = _parse_coverage_online(d.pop("coverage_online", UNSET))

        def _parse_coverage_window(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_window = _parse_coverage_window(d.pop("coverage_window", UNSET))

        def _parse_coverage_eval(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_eval = _parse_coverage_eval(d.pop("coverage_eval", UNSET))

        def _parse_q_hat(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        q_hat = _parse_q_hat(d.pop("q_hat", UNSET))

        def _parse_interval_width(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        interval_width = _parse_interval_width(d.pop("interval_width", UNSET))

        train_result = cls(
            env=env,
            algorithm=algorithm,
            seed=seed,
            total_steps=total_steps,
            episodes=episodes,
            final_reward=final_reward,
            final_reward_std=final_reward_std,
            steps_per_second=steps_per_second,
            wall_seconds=wall_seconds,
            coverage_online=coverage_online,
            coverage_window=coverage_window,
            coverage_eval=coverage_eval,
            q_hat=q_hat,
            interval_width=interval_width,
        )

        train_result.additional_properties = d
        return train_result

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
