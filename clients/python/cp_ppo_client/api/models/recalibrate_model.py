from http import HTTPStatus
from typing import Any
from urllib.parse import quote

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.calibration_record import CalibrationRecord
from ...models.problem import Problem
from ...models.recalibration import Recalibration
from ...types import Response


def _get_kwargs(
    name: str,
    *,
    body: Recalibration,
) -> dict[str, Any]:
    headers: dict[str, Any] = {}

    _kwargs: dict[str, Any] = {
        "method": "post",
        "url": "/models/{name}/recalibrate".format(
            name=quote(str(name), safe=""),
        ),
    }

    _kwargs["json"] = body.to_dict()

    headers["Content-Type"] = "application/json"

    _kwargs["headers"] = headers
    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> CalibrationRecord | Problem | None:
    if response.status_code == 200:
        response_200 = CalibrationRecord.from_dict(response.json())

        return response_200

    if response.status_code == 202:
        response_202 = CalibrationRecord.from_dict(response.json())

        return response_202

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

    if client.raise_on_unexpected_status:
        raise errors.UnexpectedStatus(response.status_code, response.content)
    else:
        return None


def _build_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Response[CalibrationRecord | Problem]:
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
    body: Recalibration,
) -> Response[CalibrationRecord | Problem]:
    """Certify a model's version again.

     Queues a new certification of the version's checkpoint, on fresh episodes of the env as it
    is now (a remote env's server as it runs now): once it succeeds, `/predict` serves its
    intervals and the monitoring starts again from it. What to do when the monitoring's alarm
    is raised. Answers the queued calibration (`GET /jobs/{id}/calibrations` follows it).

    Args:
        name (str):
        body (Recalibration): What to certify again; every field is optional.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[CalibrationRecord | Problem]
    """

    kwargs = _get_kwargs(
        name=name,
        body=body,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    name: str,
    *,
    client: AuthenticatedClient | Client,
    body: Recalibration,
) -> CalibrationRecord | Problem | None:
    """Certify a model's version again.

     Queues a new certification of the version's checkpoint, on fresh episodes of the env as it
    is now (a remote env's server as it runs now): once it succeeds, `/predict` serves its
    intervals and the monitoring starts again from it. What to do when the monitoring's alarm
    is raised. Answers the queued calibration (`GET /jobs/{id}/calibrations` follows it).

    Args:
        name (str):
        body (Recalibration): What to certify again; every field is optional.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        CalibrationRecord | Problem
    """

    return sync_detailed(
        name=name,
        client=client,
        body=body,
    ).parsed


async def asyncio_detailed(
    name: str,
    *,
    client: AuthenticatedClient | Client,
    body: Recalibration,
) -> Response[CalibrationRecord | Problem]:
    """Certify a model's version again.

     Queues a new certification of the version's checkpoint, on fresh episodes of the env as it
    is now (a remote env's server as it runs now): once it succeeds, `/predict` serves its
    intervals and the monitoring starts again from it. What to do when the monitoring's alarm
    is raised. Answers the queued calibration (`GET /jobs/{id}/calibrations` follows it).

    Args:
        name (str):
        body (Recalibration): What to certify again; every field is optional.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[CalibrationRecord | Problem]
    """

    kwargs = _get_kwargs(
        name=name,
        body=body,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    name: str,
    *,
    client: AuthenticatedClient | Client,
    body: Recalibration,
) -> CalibrationRecord | Problem | None:
    """Certify a model's version again.

     Queues a new certification of the version's checkpoint, on fresh episodes of the env as it
    is now (a remote env's server as it runs now): once it succeeds, `/predict` serves its
    intervals and the monitoring starts again from it. What to do when the monitoring's alarm
    is raised. Answers the queued calibration (`GET /jobs/{id}/calibrations` follows it).

    Args:
        name (str):
        body (Recalibration): What to certify again; every field is optional.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        CalibrationRecord | Problem
    """

    return (
        await asyncio_detailed(
            name=name,
            client=client,
            body=body,
        )
    ).parsed
