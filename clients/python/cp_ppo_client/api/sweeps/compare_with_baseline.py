from http import HTTPStatus
from typing import Any
from urllib.parse import quote

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.baseline_comparisons import BaselineComparisons
from ...models.metric import Metric
from ...models.problem import Problem
from ...types import UNSET, Response, Unset


def _get_kwargs(
    id: int,
    *,
    baseline: int,
    metric: Metric | Unset = UNSET,
) -> dict[str, Any]:

    params: dict[str, Any] = {}

    params["baseline"] = baseline

    json_metric: str | Unset = UNSET
    if not isinstance(metric, Unset):
        json_metric = metric.value

    params["metric"] = json_metric

    params = {k: v for k, v in params.items() if v is not UNSET and v is not None}

    _kwargs: dict[str, Any] = {
        "method": "get",
        "url": "/sweeps/{id}/comparisons".format(
            id=quote(str(id), safe=""),
        ),
        "params": params,
    }

    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> BaselineComparisons | Problem | None:
    if response.status_code == 200:
        response_200 = BaselineComparisons.from_dict(response.json())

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

    if response.status_code == 422:
        response_422 = Problem.from_dict(response.json())

        return response_422

    if client.raise_on_unexpected_status:
        raise errors.UnexpectedStatus(response.status_code, response.content)
    else:
        return None


def _build_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Response[BaselineComparisons | Problem]:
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
    baseline: int,
    metric: Metric | Unset = UNSET,
) -> Response[BaselineComparisons | Problem]:
    """Every configuration of a sweep against one baseline at once: each as `compare` gives it,
    with its p-value also adjusted by Holm's method over the family, since several comparisons
    made at once would otherwise find a difference by chance more often than each p says.

    Args:
        id (int):
        baseline (int):
        metric (Metric | Unset): Which number of a run a comparison is about.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[BaselineComparisons | Problem]
    """

    kwargs = _get_kwargs(
        id=id,
        baseline=baseline,
        metric=metric,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    baseline: int,
    metric: Metric | Unset = UNSET,
) -> BaselineComparisons | Problem | None:
    """Every configuration of a sweep against one baseline at once: each as `compare` gives it,
    with its p-value also adjusted by Holm's method over the family, since several comparisons
    made at once would otherwise find a difference by chance more often than each p says.

    Args:
        id (int):
        baseline (int):
        metric (Metric | Unset): Which number of a run a comparison is about.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        BaselineComparisons | Problem
    """

    return sync_detailed(
        id=id,
        client=client,
        baseline=baseline,
        metric=metric,
    ).parsed


async def asyncio_detailed(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    baseline: int,
    metric: Metric | Unset = UNSET,
) -> Response[BaselineComparisons | Problem]:
    """Every configuration of a sweep against one baseline at once: each as `compare` gives it,
    with its p-value also adjusted by Holm's method over the family, since several comparisons
    made at once would otherwise find a difference by chance more often than each p says.

    Args:
        id (int):
        baseline (int):
        metric (Metric | Unset): Which number of a run a comparison is about.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[BaselineComparisons | Problem]
    """

    kwargs = _get_kwargs(
        id=id,
        baseline=baseline,
        metric=metric,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    baseline: int,
    metric: Metric | Unset = UNSET,
) -> BaselineComparisons | Problem | None:
    """Every configuration of a sweep against one baseline at once: each as `compare` gives it,
    with its p-value also adjusted by Holm's method over the family, since several comparisons
    made at once would otherwise find a difference by chance more often than each p says.

    Args:
        id (int):
        baseline (int):
        metric (Metric | Unset): Which number of a run a comparison is about.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        BaselineComparisons | Problem
    """

    return (
        await asyncio_detailed(
            id=id,
            client=client,
            baseline=baseline,
            metric=metric,
        )
    ).parsed
