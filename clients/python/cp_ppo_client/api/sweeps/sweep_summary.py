from http import HTTPStatus
from typing import Any
from urllib.parse import quote

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.problem import Problem
from ...models.sweep_summary import SweepSummary
from ...types import Response


def _get_kwargs(
    id: int,
) -> dict[str, Any]:

    _kwargs: dict[str, Any] = {
        "method": "get",
        "url": "/sweeps/{id}/summary".format(
            id=quote(str(id), safe=""),
        ),
    }

    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Problem | SweepSummary | None:
    if response.status_code == 200:
        response_200 = SweepSummary.from_dict(response.json())

        return response_200

    if response.status_code == 400:
        response_400 = Problem.from_dict(response.json())

        return response_400

    if response.status_code == 401:
        response_401 = Problem.from_dict(response.json())

        return response_401

    if response.status_code == 404:
        response_404 = Problem.from_dict(response.json())

        return response_404

    if client.raise_on_unexpected_status:
        raise errors.UnexpectedStatus(response.status_code, response.content)
    else:
        return None


def _build_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Response[Problem | SweepSummary]:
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
) -> Response[Problem | SweepSummary]:
    """A sweep's summary: per configuration, over the seeds it finished, the final reward's
    n, mean, std, median and IQM with its 95% stratified-bootstrap interval (50,000
    resamples), the mean of the last 3 evaluations, the online and certified coverage and the
    certified interval width. Works while the sweep runs (on what has finished).

    Args:
        id (int):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Problem | SweepSummary]
    """

    kwargs = _get_kwargs(
        id=id,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    id: int,
    *,
    client: AuthenticatedClient | Client,
) -> Problem | SweepSummary | None:
    """A sweep's summary: per configuration, over the seeds it finished, the final reward's
    n, mean, std, median and IQM with its 95% stratified-bootstrap interval (50,000
    resamples), the mean of the last 3 evaluations, the online and certified coverage and the
    certified interval width. Works while the sweep runs (on what has finished).

    Args:
        id (int):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Problem | SweepSummary
    """

    return sync_detailed(
        id=id,
        client=client,
    ).parsed


async def asyncio_detailed(
    id: int,
    *,
    client: AuthenticatedClient | Client,
) -> Response[Problem | SweepSummary]:
    """A sweep's summary: per configuration, over the seeds it finished, the final reward's
    n, mean, std, median and IQM with its 95% stratified-bootstrap interval (50,000
    resamples), the mean of the last 3 evaluations, the online and certified coverage and the
    certified interval width. Works while the sweep runs (on what has finished).

    Args:
        id (int):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Problem | SweepSummary]
    """

    kwargs = _get_kwargs(
        id=id,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    id: int,
    *,
    client: AuthenticatedClient | Client,
) -> Problem | SweepSummary | None:
    """A sweep's summary: per configuration, over the seeds it finished, the final reward's
    n, mean, std, median and IQM with its 95% stratified-bootstrap interval (50,000
    resamples), the mean of the last 3 evaluations, the online and certified coverage and the
    certified interval width. Works while the sweep runs (on what has finished).

    Args:
        id (int):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Problem | SweepSummary
    """

    return (
        await asyncio_detailed(
            id=id,
            client=client,
        )
    ).parsed
