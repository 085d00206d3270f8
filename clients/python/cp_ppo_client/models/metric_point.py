from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

T = TypeVar("T", bound="MetricPoint")


@_attrs_define
class MetricPoint:
    """One metric point, emitted after every update. Field names are the same in the CLI's
    `--json`, the service's API and stream, and the store. Coverage fields are None for a run
    without intervals (vanilla PPO); eval fields are set on the updates that evaluated.

        Attributes:
            step (int): Env steps done (all envs).
            update (int): Updates (rollouts) done.
            episode (int): Training episodes finished.
            entropy (float):
            policy_loss (float):
            value_loss (float):
            clip_fraction (float):
            approx_kl (float):
            steps_per_second (float): Training env steps per second of training wall time (evaluation excluded), cumulative.
            train_reward (float | None | Unset): Mean return of the last 100 finished training episodes (SB3's
                `ep_rew_mean`).
            eval_reward_mean (float | None | Unset):
            eval_reward_std (float | None | Unset):
            q_hat (float | None | Unset): The conformal quantile after this update (None while infinite or without
                intervals).
            coverage_online (float | None | Unset): Out-of-sample coverage of this update's rollout, before it entered the
                window.
            coverage_online_cumulative (float | None | Unset): The same over every tuple of the run's calibrated rollouts so
                far: the burn-in (rollouts
                that met the initial q = 1, before any calibration on data) is left out.
            coverage_online_median (float | None | Unset): Median and quartiles of the per-rollout `coverage_online` over
                the calibrated rollouts so
                far: the mean hides a heavy left tail.
            coverage_online_q25 (float | None | Unset):
            coverage_online_q75 (float | None | Unset):
            infinite_share (float | None | Unset): Share of infinite intervals over the calibrated rollouts' tuples so far.
            coverage_window (float | None | Unset): In-sample coverage of the calibration window by its own q-hat.
            coverage_eval (float | None | Unset): Coverage of Monte-Carlo returns on this evaluation's episodes.
            interval_width (float | None | Unset): Mean interval width 2 q sigma over this rollout (None when any interval
                was infinite).
            interval_width_median (float | None | Unset): Median interval width over this rollout (None when it is
                infinite).
            interval_infinite_share (float | None | Unset): Share of this rollout's intervals that were infinite.
            alpha_t (float | None | Unset): ACI's level after this rollout's last tuple (alpha in the other modes).
            uncertainty_loss (float | None | Unset):
            beta_mean (float | None | Unset):
    """

    step: int
    update: int
    episode: int
    entropy: float
    policy_loss: float
    value_loss: float
    clip_fraction: float
    approx_kl: float
    steps_per_second: float
    train_reward: float | None | Unset = UNSET
    eval_reward_mean: float | None | Unset = UNSET
    eval_reward_std: float | None | Unset = UNSET
    q_hat: float | None | Unset = UNSET
    coverage_online: float | None | Unset = UNSET
    coverage_online_cumulative: float | None | Unset = UNSET
    coverage_online_median: float | None | Unset = UNSET
    coverage_online_q25: float | None | Unset = UNSET
    coverage_online_q75: float | None | Unset = UNSET
    infinite_share: float | None | Unset = UNSET
    coverage_window: float | None | Unset = UNSET
    coverage_eval: float | None | Unset = UNSET
    interval_width: float | None | Unset = UNSET
    interval_width_median: float | None | Unset = UNSET
    interval_infinite_share: float | None | Unset = UNSET
    alpha_t: float | None | Unset = UNSET
    uncertainty_loss: float | None | Unset = UNSET
    beta_mean: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        step = self.step

        update = self.update

        episode = self.episode

        entropy = self.entropy

        policy_loss = self.policy_loss

        value_loss = self.value_loss

        clip_fraction = self.clip_fraction

        approx_kl = self.approx_kl

        steps_per_second = self.steps_per_second

        train_reward: float | None | Unset
        if isinstance(self.train_reward, Unset):
            train_reward = UNSET
        else:
            train_reward = self.train_reward

        eval_reward_mean: float | None | Unset
        if isinstance(self.eval_reward_mean, Unset):
            eval_reward_mean = UNSET
        else:
            eval_reward_mean = self.eval_reward_mean

        eval_reward_std: float | None | Unset
        if isinstance(self.eval_reward_std, Unset):
            eval_reward_std = UNSET
        else:
            eval_reward_std = self.eval_reward_std

        q_hat: float | None | Unset
        if isinstance(self.q_hat, Unset):
            q_hat = UNSET
        else:
            q_hat = self.q_hat

        coverage_online: float | None | Unset
        if isinstance(self.coverage_online, Unset):
            coverage_online = UNSET
        else:
            coverage_online = self.coverage_online

        coverage_online_cumulative: float | None | Unset
        if isinstance(self.coverage_online_cumulative, Unset):
            coverage_online_cumulative = UNSET
        else:
            coverage_online_cumulative = self.coverage_online_cumulative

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

        interval_infinite_share: float | None | Unset
        if isinstance(self.interval_infinite_share, Unset):
            interval_infinite_share = UNSET
        else:
            interval_infinite_share = self.interval_infinite_share

        alpha_t: float | None | Unset
        if isinstance(self.alpha_t, Unset):
            alpha_t = UNSET
        else:
            alpha_t = self.alpha_t

        uncertainty_loss: float | None | Unset
        if isinstance(self.uncertainty_loss, Unset):
            uncertainty_loss = UNSET
        else:
            uncertainty_loss = self.uncertainty_loss

        beta_mean: float | None | Unset
        if isinstance(self.beta_mean, Unset):
            beta_mean = UNSET
        else:
            beta_mean = self.beta_mean

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "step": step,
                "update": update,
                "episode": episode,
                "entropy": entropy,
                "policy_loss": policy_loss,
                "value_loss": value_loss,
                "clip_fraction": clip_fraction,
                "approx_kl": approx_kl,
                "steps_per_second": steps_per_second,
            }
        )
        if train_reward is not UNSET:
            field_dict["train_reward"] = train_reward
        if eval_reward_mean is not UNSET:
            field_dict["eval_reward_mean"] = eval_reward_mean
        if eval_reward_std is not UNSET:
            field_dict["eval_reward_std"] = eval_reward_std
        if q_hat is not UNSET:
            field_dict["q_hat"] = q_hat
        if coverage_online is not UNSET:
            field_dict["coverage_online"] = coverage_online
        if coverage_online_cumulative is not UNSET:
            field_dict["coverage_online_cumulative"] = coverage_online_cumulative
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
        if interval_width is not UNSET:
            field_dict["interval_width"] = interval_width
        if interval_width_median is not UNSET:
            field_dict["interval_width_median"] = interval_width_median
        if interval_infinite_share is not UNSET:
            field_dict["interval_infinite_share"] = interval_infinite_share
        if alpha_t is not UNSET:
            field_dict["alpha_t"] = alpha_t
        if uncertainty_loss is not UNSET:
            field_dict["uncertainty_loss"] = uncertainty_loss
        if beta_mean is not UNSET:
            field_dict["beta_mean"] = beta_mean

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        step = d.pop("step")

        update = d.pop("update")

        episode = d.pop("episode")

        entropy = d.pop("entropy")

        policy_loss = d.pop("policy_loss")

        value_loss = d.pop("value_loss")

        clip_fraction = d.pop("clip_fraction")

        approx_kl = d.pop("approx_kl")

        steps_per_second = d.pop("steps_per_second")

        def _parse_train_reward(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        train_reward = _parse_train_reward(d.pop("train_reward", UNSET))

        def _parse_eval_reward_mean(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        eval_reward_mean = _parse_eval_reward_mean(d.pop("eval_reward_mean", UNSET))

        def _parse_eval_reward_std(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        eval_reward_std = _parse_eval_reward_std(d.pop("eval_reward_std", UNSET))

        def _parse_q_hat(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        q_hat = _parse_q_hat(d.pop("q_hat", UNSET))

        def _parse_coverage_online(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_online = _parse_coverage_online(d.pop("coverage_online", UNSET))

        def _parse_coverage_online_cumulative(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        coverage_online_cumulative = _parse_coverage_online_cumulative(
            d.pop("coverage_online_cumulative", UNSET)
        )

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

        def _parse_interval_infinite_share(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        interval_infinite_share = _parse_interval_infinite_share(
            d.pop("interval_infinite_share", UNSET)
        )

        def _parse_alpha_t(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        alpha_t = _parse_alpha_t(d.pop("alpha_t", UNSET))

        def _parse_uncertainty_loss(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        uncertainty_loss = _parse_uncertainty_loss(d.pop("uncertainty_loss", UNSET))

        def _parse_beta_mean(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        beta_mean = _parse_beta_mean(d.pop("beta_mean", UNSET))

        metric_point = cls(
            step=step,
            update=update,
            episode=episode,
            entropy=entropy,
            policy_loss=policy_loss,
            value_loss=value_loss,
            clip_fraction=clip_fraction,
            approx_kl=approx_kl,
            steps_per_second=steps_per_second,
            train_reward=train_reward,
            eval_reward_mean=eval_reward_mean,
            eval_reward_std=eval_reward_std,
            q_hat=q_hat,
            coverage_online=coverage_online,
            coverage_online_cumulative=coverage_online_cumulative,
            coverage_online_median=coverage_online_median,
            coverage_online_q25=coverage_online_q25,
            coverage_online_q75=coverage_online_q75,
            infinite_share=infinite_share,
            coverage_window=coverage_window,
            coverage_eval=coverage_eval,
            interval_width=interval_width,
            interval_width_median=interval_width_median,
            interval_infinite_share=interval_infinite_share,
            alpha_t=alpha_t,
            uncertainty_loss=uncertainty_loss,
            beta_mean=beta_mean,
        )

        metric_point.additional_properties = d
        return metric_point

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
