"""The generated client and the stream helper against a real server: a job from creation to
its final status, its metrics, a prediction, and errors as typed problems."""

from __future__ import annotations

import math
import time

import pytest

from cp_ppo_client import AuthenticatedClient, Client
from cp_ppo_client.api.jobs import create_job, get_job, get_metrics
from cp_ppo_client.api.envs import list_envs
from cp_ppo_client.api.predict import predict
from cp_ppo_client.models import (
    CalibrationKind,
    ConfigOverrides,
    Job,
    JobStatus,
    MetricHistory,
    MetricPoint,
    PredictRequest,
    PredictResponse,
    Problem,
    StatusEvent,
)
from cp_ppo_stream import stream

# A CartPole run of about a second: 8 updates of 256 steps, 4 evaluations.
SHORT_JOB = {
    "env": "CartPole-v1",
    "total_steps": 2048,
    "n_steps": 256,
    "n_epochs": 1,
    "n_min": 50,
    "n_update": 2,
    "n_evaluations": 4,
    "eval_episodes": 2,
}


@pytest.fixture(scope="module")
def client(start_server) -> Client:
    return Client(base_url=start_server(), raise_on_unexpected_status=True)


def test_a_job_streams_to_success_and_then_predicts_intervals(client: Client) -> None:
    created = create_job.sync_detailed(client=client, body=ConfigOverrides(**SHORT_JOB))
    assert created.status_code == 201
    job = created.parsed
    assert isinstance(job, Job)
    assert job.config.total_steps == 2048 and job.config.alpha == 0.1

    messages = list(stream(client, job.id))
    final = messages[-1]
    assert isinstance(final, StatusEvent) and final.status == JobStatus.SUCCEEDED
    assert final.steps_done == 2048 and final.result.final_reward > 0
    points = [m for m in messages if isinstance(m, MetricPoint)]
    assert [p.step for p in points] == [256 * (i + 1) for i in range(8)]
    assert sum(p.eval_reward_mean is not None for p in points) == 4

    history = get_metrics.sync(job.id, client=client, since=0)
    assert isinstance(history, MetricHistory)
    assert [p.to_dict() for p in history.points] == [p.to_dict() for p in points]
    assert get_metrics.sync(job.id, client=client, since=1024).points[0].step == 1280

    done = get_job.sync(job.id, client=client)
    assert done.status == JobStatus.SUCCEEDED and done.progress.fraction == 1.0

    answer = predict.sync(
        client=client,
        body=PredictRequest(job_id=job.id, states=[[0.0, 0.0, 0.0, 0.0], [0.1, 0.5, -0.05, -0.5]]),
    )
    assert isinstance(answer, PredictResponse) and len(answer.predictions) == 2
    # The job certified its final checkpoint before it succeeded: that is what answers.
    assert answer.calibration.kind == CalibrationKind.CERTIFIED
    assert answer.calibration.calibration_id == done.certification.id
    q = answer.calibration.q_hat
    for p in answer.predictions:
        assert p.lower <= p.value <= p.upper
        assert math.isclose(p.upper - p.lower, 2 * q * p.sigma, rel_tol=1e-6)
        assert p.action in (0, 1)
        assert math.isclose(sum(p.distribution.probabilities), 1.0, rel_tol=1e-6)


def test_an_out_of_range_alpha_is_a_typed_422_problem(client: Client) -> None:
    response = create_job.sync_detailed(
        client=client, body=ConfigOverrides(env="CartPole-v1", alpha=1.5)
    )
    assert response.status_code == 422
    assert isinstance(response.parsed, Problem)
    assert response.parsed.status == 422 and "alpha" in response.parsed.detail


def test_with_a_token_the_client_and_the_stream_authenticate(start_server) -> None:
    base_url = start_server("--api-token", "s3cret")
    anonymous = list_envs.sync_detailed(client=Client(base_url=base_url))
    assert anonymous.status_code == 401 and isinstance(anonymous.parsed, Problem)

    client = AuthenticatedClient(base_url=base_url, token="s3cret")
    assert "CartPole-v1" in [env.id for env in list_envs.sync(client=client)]
    job = create_job.sync(client=client, body=ConfigOverrides(**SHORT_JOB))
    final = list(stream(client, job.id))[-1]
    assert isinstance(final, StatusEvent) and final.status == JobStatus.SUCCEEDED


def test_a_sweep_runs_on_shared_seeds_and_compares_its_configs(client: Client) -> None:
    from cp_ppo_client.api.sweeps import compare_configs, create_sweep, get_sweep, sweep_summary
    from cp_ppo_client.models import Comparison, SweepDetail, SweepSpec, SweepStatus, SweepSummary

    spec = SweepSpec.from_dict(
        {
            "name": "ppo vs cp-ppo",
            "base": {**SHORT_JOB, "certify_episodes": 40, "certify_test_episodes": 20},
            "parameters": {"algorithm": {"values": ["ppo", "cp-ppo"]}},
            "seeds": [0, 1, 2],
        }
    )
    created = create_sweep.sync_detailed(client=client, body=spec)
    assert created.status_code == 201
    sweep_id = created.parsed.id
    deadline = time.monotonic() + 120
    while True:
        detail = get_sweep.sync(sweep_id, client=client)
        assert isinstance(detail, SweepDetail)
        if detail.status == SweepStatus.SUCCEEDED:
            break
        assert time.monotonic() < deadline, detail.to_dict()
        time.sleep(0.2)
    assert [c.parameters.to_dict() for c in detail.configs] == [
        {"algorithm": "ppo"},
        {"algorithm": "cp-ppo"},
    ]
    assert all([r.seed for r in c.jobs] == [0, 1, 2] for c in detail.configs)

    summary = sweep_summary.sync(sweep_id, client=client)
    assert isinstance(summary, SweepSummary)
    for config in summary.configs:
        assert config.n == 3
        assert config.iqm.low <= config.iqm.value <= config.iqm.high

    compared = compare_configs.sync(sweep_id, client=client, a=0, b=1)
    assert isinstance(compared, Comparison) and compared.pairs == 3
    rewards = [[r.final_reward for r in c.jobs] for c in detail.configs]
    mean = sum(b - a for a, b in zip(*rewards)) / 3
    assert math.isclose(compared.difference.value, mean, rel_tol=1e-9, abs_tol=1e-9)
    assert compared.difference.low <= mean <= compared.difference.high
    assert 0.0 <= compared.probability_of_improvement.value <= 1.0


def test_a_named_model_answers_by_alias_and_takes_feedback(client: Client) -> None:
    from cp_ppo_client.api.models import create_model, create_model_version, get_model, set_model_alias
    from cp_ppo_client.api.predict import post_feedback
    from cp_ppo_client.models import (
        AliasTarget,
        CertifiedPolicy,
        FeedbackItem,
        FeedbackRequest,
        NewModel,
        NewVersion,
    )

    job = create_job.sync(client=client, body=ConfigOverrides(**SHORT_JOB))
    final = list(stream(client, job.id))[-1]
    assert final.status == JobStatus.SUCCEEDED
    assert create_model.sync_detailed(client=client, body=NewModel(name="py-cartpole")).status_code == 201
    version = create_model_version.sync("py-cartpole", client=client, body=NewVersion(job_id=job.id))
    assert version.version == 1 and version.certified[0].policy == CertifiedPolicy.SAMPLED
    moved = set_model_alias.sync("py-cartpole", "champion", client=client, body=AliasTarget(version=1))
    assert moved.previous is None

    response = predict.sync_detailed(
        client=client,
        body=PredictRequest(model="py-cartpole@champion", states=[[0.0, 0.0, 0.0, 0.0]], alphas=[0.05, 0.2]),
    )
    answer = response.parsed
    assert answer.model.name == "py-cartpole" and answer.model.version == 1 and answer.model.alias == "champion"
    assert response.headers["served-by"].startswith('model="py-cartpole", version=1, ')
    prediction = answer.predictions[0]
    wide, narrow = prediction.intervals
    assert wide.lower <= narrow.lower <= narrow.upper <= wide.upper

    taken = post_feedback.sync(
        client=client,
        body=FeedbackRequest(feedback=[FeedbackItem(prediction_id=prediction.prediction_id, realized_return=prediction.value)]),
    )
    assert taken.accepted == 1 and taken.monitors[0].n == 1 and taken.monitors[0].coverage == 1.0
    model = get_model.sync("py-cartpole", client=client)
    monitoring = model.versions[0].certified[0].monitoring
    assert model.versions[0].aliases == ["champion"] and monitoring.n == 1 and monitoring.alarm is False
