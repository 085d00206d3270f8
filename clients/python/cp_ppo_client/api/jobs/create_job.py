from http import HTTPStatus
from typing import Any

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.config_overrides import ConfigOverrides
from ...models.job import Job
from ...models.problem import Problem
from ...types import UNSET, Response, Unset


def _get_kwargs(
    *,
    body: ConfigOverrides,
    idempotency_key: None | str | Unset = UNSET,
) -> dict[str, Any]:
    headers: dict[str, Any] = {}
    if not isinstance(idempotency_key, Unset):
        headers["Idempotency-Key"] = idempotency_key

    _kwargs: dict[str, Any] = {
        "method": "post",
        "url": "/jobs",
    }

    _kwargs["json"] = body.to_dict()

    headers["Content-Type"] = "application/json"

    _kwargs["headers"] = headers
    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Job | Problem | None:
    if response.status_code == 200:
        response_200 = Job.from_dict(response.json())

        return response_200

    if response.status_code == 201:
        response_201 = Job.from_dict(response.json())

        return response_201

    if response.status_code == 400:
        response_400 = Problem.from_dict(response.json())

        return response_400

    if response.status_code == 401:
        response_401 = Problem.from_dict(response.json())

        return response_401

    if response.status_code == 403:
        response_403 = Problem.from_dict(response.json())

        return response_403

    if response.status_code == 413:
        response_413 = Problem.from_dict(response.json())

        return response_413

    if response.status_code == 415:
        response_415 = Problem.from_dict(response.json())

        return response_415

    if response.status_code == 422:
        response_422 = Problem.from_dict(response.json())

        return response_422

    if response.status_code == 429:
        response_429 = Problem.from_dict(response.json())

        return response_429

    if response.status_code == 507:
        response_507 = Problem.from_dict(response.json())

        return response_507

    if client.raise_on_unexpected_status:
        raise errors.UnexpectedStatus(response.status_code, response.content)
    else:
        return None


def _build_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Response[Job | Problem]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    *,
    client: AuthenticatedClient | Client,
    body: ConfigOverrides,
    idempotency_key: None | str | Unset = UNSET,
) -> Response[Job | Problem]:
    """Create a training job.

     Every field but `env` is optional and defaults to the paper's preset for the env
    (Table 2); unknown fields are rejected. Send an `Idempotency-Key` header to make a retried
    POST return the job the first one created instead of a second job.

    Args:
        idempotency_key (None | str | Unset):
        body (ConfigOverrides): Every field of [`TrainConfig`] as optional: what a user posts or
            types. A field not
            given takes the preset of the env and algorithm.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Job | Problem]
    """

    kwargs = _get_kwargs(
        body=body,
        idempotency_key=idempotency_key,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    *,
    client: AuthenticatedClient | Client,
    body: ConfigOverrides,
    idempotency_key: None | str | Unset = UNSET,
) -> Job | Problem | None:
    """Create a training job.

     Every field but `env` is optional and defaults to the paper's preset for the env
    (Table 2); unknown fields are rejected. Send an `Idempotency-Key` header to make a retried
    POST return the job the first one created instead of a second job.

    Args:
        idempotency_key (None | str | Unset):
        body (ConfigOverrides): Every field of [`TrainConfig`] as optional: what a user posts or
            types. A field not
            given takes the preset of the env and algorithm.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Job | Problem
    """

    return sync_detailed(
        client=client,
        body=body,
        idempotency_key=idempotency_key,
    ).parsed


async def asyncio_detailed(
    *,
    client: AuthenticatedClient | Client,
    body: ConfigOverrides,
    idempotency_key: None | str | Unset = UNSET,
) -> Response[Job | Problem]:
    """Create a training job.

     Every field but `env` is optional and defaults to the paper's preset for the env
    (Table 2); unknown fields are rejected. Send an `Idempotency-Key` header to make a retried
    POST return the job the first one created instead of a second job.

    Args:
        idempotency_key (None | str | Unset):
        body (ConfigOverrides): Every field of [`TrainConfig`] as optional: what a user posts or
            types. A field not
            given takes the preset of the env and algorithm.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Job | Problem]
    """

    kwargs = _get_kwargs(
        body=body,
        idempotency_key=idempotency_key,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    *,
    client: AuthenticatedClient | Client,
    body: ConfigOverrides,
    idempotency_key: None | str | Unset = UNSET,
) -> Job | Problem | None:
    """Create a training job.

     Every field but `env` is optional and defaults to the paper's preset for the env
    (Table 2); unknown fields are rejected. Send an `Idempotency-Key` header to make a retried
    POST return the job the first one created instead of a second job.

    Args:
        idempotency_key (None | str | Unset):
        body (ConfigOverrides): Every field of [`TrainConfig`] as optional: what a user posts or
            types. A field not
            given takes the preset of the env and algorithm.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Job | Problem
    """

    return (
        await asyncio_detailed(
            client=client,
            body=body,
            idempotency_key=idempotency_key,
        )
    ).parsed
