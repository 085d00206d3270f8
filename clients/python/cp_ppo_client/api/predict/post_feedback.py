from http import HTTPStatus
from typing import Any

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.feedback_answer import FeedbackAnswer
from ...models.feedback_request import FeedbackRequest
from ...models.problem import Problem
from ...types import Response


def _get_kwargs(
    *,
    body: FeedbackRequest,
) -> dict[str, Any]:
    headers: dict[str, Any] = {}

    _kwargs: dict[str, Any] = {
        "method": "post",
        "url": "/predictions/feedback",
    }

    _kwargs["json"] = body.to_dict()

    headers["Content-Type"] = "application/json"

    _kwargs["headers"] = headers
    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> FeedbackAnswer | Problem | None:
    if response.status_code == 200:
        response_200 = FeedbackAnswer.from_dict(response.json())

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
) -> Response[FeedbackAnswer | Problem]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    *,
    client: AuthenticatedClient | Client,
    body: FeedbackRequest,
) -> Response[FeedbackAnswer | Problem]:
    """Feed back realized returns.

     For predictions with certified intervals (those with a `prediction_id`): each realized
    return G(s) is scored |G - V| / max(sigma, 1e-6) as the certification scores, and the
    certification's monitor takes it: the live coverage, and a conformal test martingale whose
    alarm says the world no longer looks like the certified one. The certification drew one
    state uniformly per episode: feedback for every state of each trajectory weighs long
    episodes more, which is itself a difference the martingale may see. Each calibration's
    feedback in a batch is taken in one transaction, and a prediction's feedback posted again
    counts once, so a batch that failed part way is safe to post again whole.

    Args:
        body (FeedbackRequest):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[FeedbackAnswer | Problem]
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
    body: FeedbackRequest,
) -> FeedbackAnswer | Problem | None:
    """Feed back realized returns.

     For predictions with certified intervals (those with a `prediction_id`): each realized
    return G(s) is scored |G - V| / max(sigma, 1e-6) as the certification scores, and the
    certification's monitor takes it: the live coverage, and a conformal test martingale whose
    alarm says the world no longer looks like the certified one. The certification drew one
    state uniformly per episode: feedback for every state of each trajectory weighs long
    episodes more, which is itself a difference the martingale may see. Each calibration's
    feedback in a batch is taken in one transaction, and a prediction's feedback posted again
    counts once, so a batch that failed part way is safe to post again whole.

    Args:
        body (FeedbackRequest):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        FeedbackAnswer | Problem
    """

    return sync_detailed(
        client=client,
        body=body,
    ).parsed


async def asyncio_detailed(
    *,
    client: AuthenticatedClient | Client,
    body: FeedbackRequest,
) -> Response[FeedbackAnswer | Problem]:
    """Feed back realized returns.

     For predictions with certified intervals (those with a `prediction_id`): each realized
    return G(s) is scored |G - V| / max(sigma, 1e-6) as the certification scores, and the
    certification's monitor takes it: the live coverage, and a conformal test martingale whose
    alarm says the world no longer looks like the certified one. The certification drew one
    state uniformly per episode: feedback for every state of each trajectory weighs long
    episodes more, which is itself a difference the martingale may see. Each calibration's
    feedback in a batch is taken in one transaction, and a prediction's feedback posted again
    counts once, so a batch that failed part way is safe to post again whole.

    Args:
        body (FeedbackRequest):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[FeedbackAnswer | Problem]
    """

    kwargs = _get_kwargs(
        body=body,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    *,
    client: AuthenticatedClient | Client,
    body: FeedbackRequest,
) -> FeedbackAnswer | Problem | None:
    """Feed back realized returns.

     For predictions with certified intervals (those with a `prediction_id`): each realized
    return G(s) is scored |G - V| / max(sigma, 1e-6) as the certification scores, and the
    certification's monitor takes it: the live coverage, and a conformal test martingale whose
    alarm says the world no longer looks like the certified one. The certification drew one
    state uniformly per episode: feedback for every state of each trajectory weighs long
    episodes more, which is itself a difference the martingale may see. Each calibration's
    feedback in a batch is taken in one transaction, and a prediction's feedback posted again
    counts once, so a batch that failed part way is safe to post again whole.

    Args:
        body (FeedbackRequest):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        FeedbackAnswer | Problem
    """

    return (
        await asyncio_detailed(
            client=client,
            body=body,
        )
    ).parsed
