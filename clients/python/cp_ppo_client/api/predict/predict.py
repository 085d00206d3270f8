from http import HTTPStatus
from typing import Any

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.predict_request import PredictRequest
from ...models.predict_response import PredictResponse
from ...models.problem import Problem
from ...types import Response


def _get_kwargs(
    *,
    body: PredictRequest,
) -> dict[str, Any]:
    headers: dict[str, Any] = {}

    _kwargs: dict[str, Any] = {
        "method": "post",
        "url": "/predict",
    }

    _kwargs["json"] = body.to_dict()

    headers["Content-Type"] = "application/json"

    _kwargs["headers"] = headers
    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> PredictResponse | Problem | None:
    if response.status_code == 200:
        response_200 = PredictResponse.from_dict(response.json())

        return response_200

    if response.status_code == 400:
        response_400 = Problem.from_dict(response.json())

        return response_400

    if response.status_code == 401:
        response_401 = Problem.from_dict(response.json())

        return response_401

    if response.status_code == 403:
        response_403 = Problem.from_dict(response.json())

        return response_403

    if response.status_code == 404:
        response_404 = Problem.from_dict(response.json())

        return response_404

    if response.status_code == 409:
        response_409 = Problem.from_dict(response.json())

        return response_409

    if response.status_code == 413:
        response_413 = Problem.from_dict(response.json())

        return response_413

    if response.status_code == 415:
        response_415 = Problem.from_dict(response.json())

        return response_415

    if response.status_code == 422:
        response_422 = Problem.from_dict(response.json())

        return response_422

    if client.raise_on_unexpected_status:
        raise errors.UnexpectedStatus(response.status_code, response.content)
    else:
        return None


def _build_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Response[PredictResponse | Problem]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    *,
    client: AuthenticatedClient | Client,
    body: PredictRequest,
) -> Response[PredictResponse | Problem]:
    """Value intervals and actions for states.

     From a job's checkpoint (`job_id`, `checkpoint`) or a named model's version (`model`:
    `name`, `name@alias`, `name/3`); the response and its `Served-By` header name the model,
    version, job, checkpoint and calibration that answered.

    For each state: `value` V(s), `sigma` sigma(s), the interval `lower`/`upper`, the
    deterministic `action` and the policy's `distribution`. The interval is for G(s), the
    discounted return-to-go of an episode continued from s with actions sampled from
    `distribution` (Gaussian samples clipped to the action bounds), not cut by the time limit.
    `calibration` says how it was calibrated: `certified` (the checkpoint's certified
    calibration: P(G(s) in interval) >= 1 - alpha for one state drawn uniformly per episode of
    the policy), `online`
    (the training window's q-hat: no guarantee) or `none`. Works on running and finished jobs.

    Args:
        body (PredictRequest):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[PredictResponse | Problem]
    """

    kwargs = _get_kwargs(
        body=body,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    *,
    client: AuthenticatedClient | Client,
    body: PredictRequest,
) -> PredictResponse | Problem | None:
    """Value intervals and actions for states.

     From a job's checkpoint (`job_id`, `checkpoint`) or a named model's version (`model`:
    `name`, `name@alias`, `name/3`); the response and its `Served-By` header name the model,
    version, job, checkpoint and calibration that answered.

    For each state: `value` V(s), `sigma` sigma(s), the interval `lower`/`upper`, the
    deterministic `action` and the policy's `distribution`. The interval is for G(s), the
    discounted return-to-go of an episode continued from s with actions sampled from
    `distribution` (Gaussian samples clipped to the action bounds), not cut by the time limit.
    `calibration` says how it was calibrated: `certified` (the checkpoint's certified
    calibration: P(G(s) in interval) >= 1 - alpha for one state drawn uniformly per episode of
    the policy), `online`
    (the training window's q-hat: no guarantee) or `none`. Works on running and finished jobs.

    Args:
        body (PredictRequest):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        PredictResponse | Problem
    """

    return sync_detailed(
        client=client,
        body=body,
    ).parsed


async def asyncio_detailed(
    *,
    client: AuthenticatedClient | Client,
    body: PredictRequest,
) -> Response[PredictResponse | Problem]:
    """Value intervals and actions for states.

     From a job's checkpoint (`job_id`, `checkpoint`) or a named model's version (`model`:
    `name`, `name@alias`, `name/3`); the response and its `Served-By` header name the model,
    version, job, checkpoint and calibration that answered.

    For each state: `value` V(s), `sigma` sigma(s), the interval `lower`/`upper`, the
    deterministic `action` and the policy's `distribution`. The interval is for G(s), the
    discounted return-to-go of an episode continued from s with actions sampled from
    `distribution` (Gaussian samples clipped to the action bounds), not cut by the time limit.
    `calibration` says how it was calibrated: `certified` (the checkpoint's certified
    calibration: P(G(s) in interval) >= 1 - alpha for one state drawn uniformly per episode of
    the policy), `online`
    (the training window's q-hat: no guarantee) or `none`. Works on running and finished jobs.

    Args:
        body (PredictRequest):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[PredictResponse | Problem]
    """

    kwargs = _get_kwargs(
        body=body,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    *,
    client: AuthenticatedClient | Client,
    body: PredictRequest,
) -> PredictResponse | Problem | None:
    """Value intervals and actions for states.

     From a job's checkpoint (`job_id`, `checkpoint`) or a named model's version (`model`:
    `name`, `name@alias`, `name/3`); the response and its `Served-By` header name the model,
    version, job, checkpoint and calibration that answered.

    For each state: `value` V(s), `sigma` sigma(s), the interval `lower`/`upper`, the
    deterministic `action` and the policy's `distribution`. The interval is for G(s), the
    discounted return-to-go of an episode continued from s with actions sampled from
    `distribution` (Gaussian samples clipped to the action bounds), not cut by the time limit.
    `calibration` says how it was calibrated: `certified` (the checkpoint's certified
    calibration: P(G(s) in interval) >= 1 - alpha for one state drawn uniformly per episode of
    the policy), `online`
    (the training window's q-hat: no guarantee) or `none`. Works on running and finished jobs.

    Args:
        body (PredictRequest):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        PredictResponse | Problem
    """

    return (
        await asyncio_detailed(
            client=client,
            body=body,
        )
    ).parsed
