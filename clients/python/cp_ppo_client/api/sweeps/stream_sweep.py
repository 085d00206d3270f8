from http import HTTPStatus
from typing import Any, cast
from urllib.parse import quote

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.problem import Problem
from ...types import UNSET, Response, Unset


def _get_kwargs(
    id: int,
    *,
    token: str | Unset = UNSET,
) -> dict[str, Any]:

    params: dict[str, Any] = {}

    params["token"] = token

    params = {k: v for k, v in params.items() if v is not UNSET and v is not None}

    _kwargs: dict[str, Any] = {
        "method": "get",
        "url": "/sweeps/{id}/stream".format(
            id=quote(str(id), safe=""),
        ),
        "params": params,
    }

    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Any | Problem | None:
    if response.status_code == 101:
        response_101 = cast(Any, None)
        return response_101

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

    if response.status_code == 429:
        response_429 = Problem.from_dict(response.json())

        return response_429

    if client.raise_on_unexpected_status:
        raise errors.UnexpectedStatus(response.status_code, response.content)
    else:
        return None


def _build_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Response[Any | Problem]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    token: str | Unset = UNSET,
) -> Response[Any | Problem]:
    """Follow a sweep's progress over a WebSocket.

     Each message is the sweep as `GET /sweeps/{id}` shows it without its configurations
    (schema `Sweep`: status and progress), sent on connect and whenever it changes (read every
    second); the stream closes after the message that shows the sweep ended. With an API token,
    send it as the `Authorization` header or as `?token=`. Bounded as the job stream is (pings,
    idle and send timeouts, 256 streams in all and 32 per sweep).

    Args:
        id (int):
        token (str | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Any | Problem]
    """

    kwargs = _get_kwargs(
        id=id,
        token=token,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    token: str | Unset = UNSET,
) -> Any | Problem | None:
    """Follow a sweep's progress over a WebSocket.

     Each message is the sweep as `GET /sweeps/{id}` shows it without its configurations
    (schema `Sweep`: status and progress), sent on connect and whenever it changes (read every
    second); the stream closes after the message that shows the sweep ended. With an API token,
    send it as the `Authorization` header or as `?token=`. Bounded as the job stream is (pings,
    idle and send timeouts, 256 streams in all and 32 per sweep).

    Args:
        id (int):
        token (str | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Any | Problem
    """

    return sync_detailed(
        id=id,
        client=client,
        token=token,
    ).parsed


async def asyncio_detailed(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    token: str | Unset = UNSET,
) -> Response[Any | Problem]:
    """Follow a sweep's progress over a WebSocket.

     Each message is the sweep as `GET /sweeps/{id}` shows it without its configurations
    (schema `Sweep`: status and progress), sent on connect and whenever it changes (read every
    second); the stream closes after the message that shows the sweep ended. With an API token,
    send it as the `Authorization` header or as `?token=`. Bounded as the job stream is (pings,
    idle and send timeouts, 256 streams in all and 32 per sweep).

    Args:
        id (int):
        token (str | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Any | Problem]
    """

    kwargs = _get_kwargs(
        id=id,
        token=token,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    token: str | Unset = UNSET,
) -> Any | Problem | None:
    """Follow a sweep's progress over a WebSocket.

     Each message is the sweep as `GET /sweeps/{id}` shows it without its configurations
    (schema `Sweep`: status and progress), sent on connect and whenever it changes (read every
    second); the stream closes after the message that shows the sweep ended. With an API token,
    send it as the `Authorization` header or as `?token=`. Bounded as the job stream is (pings,
    idle and send timeouts, 256 streams in all and 32 per sweep).

    Args:
        id (int):
        token (str | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Any | Problem
    """

    return (
        await asyncio_detailed(
            id=id,
            client=client,
            token=token,
        )
    ).parsed
