from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.calibration_report import CalibrationReport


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
        coverage_online (float | None | Unset): Online coverage over the calibrated rollouts (burn-in left out), as
            `MetricPoint`'s
            `coverage_online_cumulative`; the next four are its spread, as there.
        coverage_online_median (float | None | Unset):
        coverage_online_q25 (float | None | Unset):
        coverage_online_q75 (float | None | Unset):
        infinite_share (float | None | Unset):
        coverage_window (float | None | Unset):
        coverage_eval (float | None | Unset):
        q_hat (float | None | Unset):
        interval_width (float | None | Unset): Mean width over the last rollout.
        interval_width_median (float | None | Unset): Median over the calibrated rollouts of each rollout's median
            width.
        calibrations (list[CalibrationReport] | Unset): With `compare_calibrations`: the online record of every
            calibration on this run's
            stream, the run's own first.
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
    coverage_online_median: float | None | Unset = UNSET
    coverage_online_q25: float | None | Unset = UNSET
    coverage_online_q75: float | None | Unset = UNSET
    infinite_share: float | None | Unset = UNSET
    coverage_window: float | None | Unset = UNSET
    coverage_eval: float | None | Unset = UNSET
    q_hat: float | None | Unset = UNSET
    interval_width: float | None | Unset = UNSET
    interval_width_median: float | None | Unset = UNSET
    calibrations: list[CalibrationReport] | Unset = UNSET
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

        coverage_online_median: float | None | Unset
        if isinstance(self.coverage_online_median, Unset):
            coverage_online_median = UNSET
        else:
            coverage_online_median = self.coverage_online_median

        coverage_online_q25: float | None | Unset
        if isinstance(self.coverage_online_q25, Unset):
            coverage_online_q25 = UNSET
        else:
            coverage_online_q25 = self.coverage_online_q25

        coverage_online_q75: float | None | Unset
        if isinstance(self.coverage_online_q75, Unset):
            coverage_online_q75 = UNSET
        else:
            coverage_online_q75 = self.coverage_online_q75

        infinite_share: float | None | Unset
        if isinstance(self.infinite_share, Unset):
            infinite_share = UNSET
        else:
            infinite_share = self.infinite_share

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

        interval_width_median: float | None | Unset
        if isinstance(self.interval_width_median, Unset):
            interval_width_median = UNSET
        else:
            interval_width_median = self.interval_width_median

        calibrations: list[dict[str, Any]] | Unset = UNSET
        if not isinstance(self.calibrations, Unset):
            calibrations = []
            for calibrations_item_data in self.calibrations:
                calibrations_item = calibrations_item_data.to_dict()
                calibrations.append(calibrations_item)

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
        if coverage_online_median is not UNSET:
            field_dict["coverage_online_median"] = coverage_online_median
        if coverage_online_q25 is not UNSET:
            field_dict["coverage_online_q25"] = coverage_online_q25
        if coverage_online_q75 is not UNSET:
            field_dict["coverage_online_q75"] = coverage_online_q75
        if infinite_share is not UNSET:
            field_dict["infinite_share"] = infinite_share
        if coverage_window is not UNSET:
            field_dict["coverage_window"] = coverage_window
        if coverage_eval is not UNSET:
            field_dict["coverage_eval"] = coverage_eval
        if q_hat is not UNSET:
            field_dict["q_hat"] = q_hat
        if interval_width is not UNSET:
            field_dict["interval_width"] = interval_width
        if interval_width_median is not UNSET:
            field_dict["interval_width_median"] = interval_width_median
        if calibrations is not UNSET:
            field_dict["calibrations"] = calibrations

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.calibration_report import CalibrationReport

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

        def _parse_coverage_online_median(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_online_median = _parse_coverage_online_median(
            d.pop("coverage_online_median", UNSET)
        )

        def _parse_coverage_online_q25(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_online_q25 = _parse_coverage_online_q25(
            d.pop("coverage_online_q25", UNSET)
        )

        def _parse_coverage_online_q75(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_online_q75 = _parse_coverage_online_q75(
            d.pop("coverage_online_q75", UNSET)
        )

        def _parse_infinite_share(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        infinite_share = _parse_infinite_share(d.pop("infinite_share", UNSET))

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

        def _parse_interval_width_median(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        interval_width_median = _parse_interval_width_median(
            d.pop("interval_width_median", UNSET)
        )

        _calibrations = d.pop("calibrations", UNSET)
        calibrations: list[CalibrationReport] | Unset = UNSET
        if _calibrations is not UNSET:
            calibrations = []
            for calibrations_item_data in _calibrations:
                calibrations_item = CalibrationReport.from_dict(calibrations_item_data)

                calibrations.append(calibrations_item)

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
            coverage_online_median=coverage_online_median,
            coverage_online_q25=coverage_online_q25,
            coverage_online_q75=coverage_online_q75,
            infinite_share=infinite_share,
            coverage_window=coverage_window,
            coverage_eval=coverage_eval,
            q_hat=q_hat,
            interval_width=interval_width,
            interval_width_median=interval_width_median,
            calibrations=calibrations,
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
