from http import HTTPStatus
from typing import Any

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.env_info import EnvInfo
from ...models.problem import Problem
from ...models.register_env import RegisterEnv
from ...types import Response


def _get_kwargs(
    *,
    body: RegisterEnv,
) -> dict[str, Any]:
    headers: dict[str, Any] = {}

    _kwargs: dict[str, Any] = {
        "method": "post",
        "url": "/envs",
    }

    _kwargs["json"] = body.to_dict()

    headers["Content-Type"] = "application/json"

    _kwargs["headers"] = headers
    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> EnvInfo | Problem | None:
    if response.status_code == 201:
        response_201 = EnvInfo.from_dict(response.json())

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
) -> Response[EnvInfo | Problem]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    *,
    client: AuthenticatedClient | Client,
    body: RegisterEnv,
) -> Response[EnvInfo | Problem]:
    """Register a remote env.

     The service connects to the env server, reads the env's spaces and time limit (the
    protocol's handshake) and stores them under `name`; jobs then name it as they name a
    built-in env. Refused with 422 when the address is not allowed, nothing answers there, the
    server does not speak the protocol, or a space is not supported.

    Args:
        body (RegisterEnv): A remote env to register.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[EnvInfo | Problem]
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
    body: RegisterEnv,
) -> EnvInfo | Problem | None:
    """Register a remote env.

     The service connects to the env server, reads the env's spaces and time limit (the
    protocol's handshake) and stores them under `name`; jobs then name it as they name a
    built-in env. Refused with 422 when the address is not allowed, nothing answers there, the
    server does not speak the protocol, or a space is not supported.

    Args:
        body (RegisterEnv): A remote env to register.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        EnvInfo | Problem
    """

    return sync_detailed(
        client=client,
        body=body,
    ).parsed


async def asyncio_detailed(
    *,
    client: AuthenticatedClient | Client,
    body: RegisterEnv,
) -> Response[EnvInfo | Problem]:
    """Register a remote env.

     The service connects to the env server, reads the env's spaces and time limit (the
    protocol's handshake) and stores them under `name`; jobs then name it as they name a
    built-in env. Refused with 422 when the address is not allowed, nothing answers there, the
    server does not speak the protocol, or a space is not supported.

    Args:
        body (RegisterEnv): A remote env to register.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[EnvInfo | Problem]
    """

    kwargs = _get_kwargs(
        body=body,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    *,
    client: AuthenticatedClient | Client,
    body: RegisterEnv,
) -> EnvInfo | Problem | None:
    """Register a remote env.

     The service connects to the env server, reads the env's spaces and time limit (the
    protocol's handshake) and stores them under `name`; jobs then name it as they name a
    built-in env. Refused with 422 when the address is not allowed, nothing answers there, the
    server does not speak the protocol, or a space is not supported.

    Args:
        body (RegisterEnv): A remote env to register.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        EnvInfo | Problem
    """

    return (
        await asyncio_detailed(
            client=client,
            body=body,
        )
    ).parsed
