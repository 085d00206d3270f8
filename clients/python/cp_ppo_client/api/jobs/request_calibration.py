from http import HTTPStatus
from typing import Any
from urllib.parse import quote

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.calibration_record import CalibrationRecord
from ...models.calibration_request import CalibrationRequest
from ...models.problem import Problem
from ...types import Response


def _get_kwargs(
    id: int,
    *,
    body: CalibrationRequest,
) -> dict[str, Any]:
    headers: dict[str, Any] = {}

    _kwargs: dict[str, Any] = {
        "method": "post",
        "url": "/jobs/{id}/calibrations".format(
            id=quote(str(id), safe=""),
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
    id: int,
    *,
    client: AuthenticatedClient | Client,
    body: CalibrationRequest,
) -> Response[CalibrationRecord | Problem]:
    """Certify a checkpoint of a job.

     Queues a certified calibration of the checkpoint: with the checkpoint frozen, `episodes`
    episodes from fresh seeds, one state drawn uniformly per episode among its steps inside the
    time limit, scored |G - V| / max(sigma, 1e-6) against its discounted return-to-go G;
    q-hat is the ceil((1 - alpha)(n + 1))-th smallest score; `test_episodes` more measure the
    coverage. A request with the options of a calibration already queued, running or
    succeeded returns that one (200) instead of a second.

    Args:
        id (int):
        body (CalibrationRequest): What to certify; every field is optional.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[CalibrationRecord | Problem]
    """

    kwargs = _get_kwargs(
        id=id,
        body=body,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    body: CalibrationRequest,
) -> CalibrationRecord | Problem | None:
    """Certify a checkpoint of a job.

     Queues a certified calibration of the checkpoint: with the checkpoint frozen, `episodes`
    episodes from fresh seeds, one state drawn uniformly per episode among its steps inside the
    time limit, scored |G - V| / max(sigma, 1e-6) against its discounted return-to-go G;
    q-hat is the ceil((1 - alpha)(n + 1))-th smallest score; `test_episodes` more measure the
    coverage. A request with the options of a calibration already queued, running or
    succeeded returns that one (200) instead of a second.

    Args:
        id (int):
        body (CalibrationRequest): What to certify; every field is optional.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        CalibrationRecord | Problem
    """

    return sync_detailed(
        id=id,
        client=client,
        body=body,
    ).parsed


async def asyncio_detailed(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    body: CalibrationRequest,
) -> Response[CalibrationRecord | Problem]:
    """Certify a checkpoint of a job.

     Queues a certified calibration of the checkpoint: with the checkpoint frozen, `episodes`
    episodes from fresh seeds, one state drawn uniformly per episode among its steps inside the
    time limit, scored |G - V| / max(sigma, 1e-6) against its discounted return-to-go G;
    q-hat is the ceil((1 - alpha)(n + 1))-th smallest score; `test_episodes` more measure the
    coverage. A request with the options of a calibration already queued, running or
    succeeded returns that one (200) instead of a second.

    Args:
        id (int):
        body (CalibrationRequest): What to certify; every field is optional.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[CalibrationRecord | Problem]
    """

    kwargs = _get_kwargs(
        id=id,
        body=body,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    body: CalibrationRequest,
) -> CalibrationRecord | Problem | None:
    """Certify a checkpoint of a job.

     Queues a certified calibration of the checkpoint: with the checkpoint frozen, `episodes`
    episodes from fresh seeds, one state drawn uniformly per episode among its steps inside the
    time limit, scored |G - V| / max(sigma, 1e-6) against its discounted return-to-go G;
    q-hat is the ceil((1 - alpha)(n + 1))-th smallest score; `test_episodes` more measure the
    coverage. A request with the options of a calibration already queued, running or
    succeeded returns that one (200) instead of a second.

    Args:
        id (int):
        body (CalibrationRequest): What to certify; every field is optional.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        CalibrationRecord | Problem
    """

    return (
        await asyncio_detailed(
            id=id,
            client=client,
            body=body,
        )
    ).parsed
