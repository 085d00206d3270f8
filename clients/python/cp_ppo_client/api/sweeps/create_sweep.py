from http import HTTPStatus
from typing import Any

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.problem import Problem
from ...models.sweep import Sweep
from ...models.sweep_spec import SweepSpec
from ...types import Response


def _get_kwargs(
    *,
    body: SweepSpec,
) -> dict[str, Any]:
    headers: dict[str, Any] = {}

    _kwargs: dict[str, Any] = {
        "method": "post",
        "url": "/sweeps",
    }

    _kwargs["json"] = body.to_dict()

    headers["Content-Type"] = "application/json"

    _kwargs["headers"] = headers
    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Problem | Sweep | None:
    if response.status_code == 201:
        response_201 = Sweep.from_dict(response.json())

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
) -> Response[Problem | Sweep]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    *,
    client: AuthenticatedClient | Client,
    body: SweepSpec,
) -> Response[Problem | Sweep]:
    """Start a sweep: every configuration of `parameters` (a grid, or `configs` random draws)
    on every seed, each run an ordinary job (`GET /jobs/{id}`) queued at once.

     `base` is a job body (`POST /jobs`) without `seed`; each parameter is a field of it, with
    `values` (a grid takes each) or a `min`/`max` range on a `linear` or `log` scale (random
    only). `max_concurrency` caps how many of its jobs train at once.

    Args:
        body (SweepSpec): A sweep as it is posted.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Problem | Sweep]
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
    body: SweepSpec,
) -> Problem | Sweep | None:
    """Start a sweep: every configuration of `parameters` (a grid, or `configs` random draws)
    on every seed, each run an ordinary job (`GET /jobs/{id}`) queued at once.

     `base` is a job body (`POST /jobs`) without `seed`; each parameter is a field of it, with
    `values` (a grid takes each) or a `min`/`max` range on a `linear` or `log` scale (random
    only). `max_concurrency` caps how many of its jobs train at once.

    Args:
        body (SweepSpec): A sweep as it is posted.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Problem | Sweep
    """

    return sync_detailed(
        client=client,
        body=body,
    ).parsed


async def asyncio_detailed(
    *,
    client: AuthenticatedClient | Client,
    body: SweepSpec,
) -> Response[Problem | Sweep]:
    """Start a sweep: every configuration of `parameters` (a grid, or `configs` random draws)
    on every seed, each run an ordinary job (`GET /jobs/{id}`) queued at once.

     `base` is a job body (`POST /jobs`) without `seed`; each parameter is a field of it, with
    `values` (a grid takes each) or a `min`/`max` range on a `linear` or `log` scale (random
    only). `max_concurrency` caps how many of its jobs train at once.

    Args:
        body (SweepSpec): A sweep as it is posted.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Problem | Sweep]
    """

    kwargs = _get_kwargs(
        body=body,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    *,
    client: AuthenticatedClient | Client,
    body: SweepSpec,
) -> Problem | Sweep | None:
    """Start a sweep: every configuration of `parameters` (a grid, or `configs` random draws)
    on every seed, each run an ordinary job (`GET /jobs/{id}`) queued at once.

     `base` is a job body (`POST /jobs`) without `seed`; each parameter is a field of it, with
    `values` (a grid takes each) or a `min`/`max` range on a `linear` or `log` scale (random
    only). `max_concurrency` caps how many of its jobs train at once.

    Args:
        body (SweepSpec): A sweep as it is posted.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Problem | Sweep
    """

    return (
        await asyncio_detailed(
            client=client,
            body=body,
        )
    ).parsed
