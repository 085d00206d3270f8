from http import HTTPStatus
from typing import Any, cast
from urllib.parse import quote

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.problem import Problem
from ...types import UNSET, Response, Unset


def _get_kwargs(
    name: str,
    *,
    token: str | Unset = UNSET,
) -> dict[str, Any]:

    params: dict[str, Any] = {}

    params["token"] = token

    params = {k: v for k, v in params.items() if v is not UNSET and v is not None}

    _kwargs: dict[str, Any] = {
        "method": "get",
        "url": "/models/{name}/stream".format(
            name=quote(str(name), safe=""),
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
    name: str,
    *,
    client: AuthenticatedClient | Client,
    token: str | Unset = UNSET,
) -> Response[Any | Problem]:
    """Follow a model over a WebSocket: its versions, aliases and monitoring.

     Each message is the model as `GET /models/{name}` shows it (schema `Model`), sent on
    connect and whenever it changed (read every second): a new version, a moved alias, feedback
    taken, an alarm raised. The stream closes when the model is deleted. With an API token, send
    it as the `Authorization` header or as `?token=`. Bounded as the job stream is.

    Args:
        name (str):
        token (str | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Any | Problem]
    """

    kwargs = _get_kwargs(
        name=name,
        token=token,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    name: str,
    *,
    client: AuthenticatedClient | Client,
    token: str | Unset = UNSET,
) -> Any | Problem | None:
    """Follow a model over a WebSocket: its versions, aliases and monitoring.

     Each message is the model as `GET /models/{name}` shows it (schema `Model`), sent on
    connect and whenever it changed (read every second): a new version, a moved alias, feedback
    taken, an alarm raised. The stream closes when the model is deleted. With an API token, send
    it as the `Authorization` header or as `?token=`. Bounded as the job stream is.

    Args:
        name (str):
        token (str | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Any | Problem
    """

    return sync_detailed(
        name=name,
        client=client,
        token=token,
    ).parsed


async def asyncio_detailed(
    name: str,
    *,
    client: AuthenticatedClient | Client,
    token: str | Unset = UNSET,
) -> Response[Any | Problem]:
    """Follow a model over a WebSocket: its versions, aliases and monitoring.

     Each message is the model as `GET /models/{name}` shows it (schema `Model`), sent on
    connect and whenever it changed (read every second): a new version, a moved alias, feedback
    taken, an alarm raised. The stream closes when the model is deleted. With an API token, send
    it as the `Authorization` header or as `?token=`. Bounded as the job stream is.

    Args:
        name (str):
        token (str | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Any | Problem]
    """

    kwargs = _get_kwargs(
        name=name,
        token=token,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    name: str,
    *,
    client: AuthenticatedClient | Client,
    token: str | Unset = UNSET,
) -> Any | Problem | None:
    """Follow a model over a WebSocket: its versions, aliases and monitoring.

     Each message is the model as `GET /models/{name}` shows it (schema `Model`), sent on
    connect and whenever it changed (read every second): a new version, a moved alias, feedback
    taken, an alarm raised. The stream closes when the model is deleted. With an API token, send
    it as the `Authorization` header or as `?token=`. Bounded as the job stream is.

    Args:
        name (str):
        token (str | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Any | Problem
    """

    return (
        await asyncio_detailed(
            name=name,
            client=client,
            token=token,
        )
    ).parsed
