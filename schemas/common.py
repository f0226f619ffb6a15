"""Shared wire types: bounded, finite, strict numbers and the base models.

Every number on the wire is finite (``NaN`` and ``inf`` are rejected), booleans are never accepted
as numbers (``strict``), sizes are positive and magnitudes bounded (SPEC §10, the bounds live in
``core.conventions``). Units: see ``core.conventions``.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr

from core import conventions as cv

FiniteFloat = Annotated[float, Field(strict=True, allow_inf_nan=False)]
#: [m] a coordinate, |x| <= 1e6
Coordinate = Annotated[
    float, Field(strict=True, allow_inf_nan=False, ge=-cv.MAX_LENGTH, le=cv.MAX_LENGTH)
]
#: [m] a strictly positive length or size, <= 1e6
Length = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=cv.MAX_LENGTH)]
#: [m] a non-negative length (margins, clearances), <= 1e6
NonNegativeLength = Annotated[
    float, Field(strict=True, allow_inf_nan=False, ge=0, le=cv.MAX_LENGTH)
]
#: [m/s] a strictly positive speed, <= 1e3
Speed = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=cv.MAX_SPEED)]
#: [m/s²] a strictly positive acceleration, <= 1e4
Acceleration = Annotated[
    float, Field(strict=True, allow_inf_nan=False, gt=0, le=cv.MAX_ACCELERATION)
]
#: [s] a strictly positive duration, <= 1e6
Duration = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=cv.MAX_DURATION)]
#: [s] a non-negative time, <= 1e6
NonNegativeDuration = Annotated[
    float, Field(strict=True, allow_inf_nan=False, ge=0, le=cv.MAX_DURATION)
]

#: a strict integer (booleans and strings rejected)
Count = Annotated[int, Field(strict=True)]
#: a strict boolean (0/1 and strings rejected)
Flag = Annotated[bool, Field(strict=True)]

RecordingState = Literal["kept", "dropped", "failed", "disabled"]


class RequestModel(BaseModel):
    """Base of every request body: unknown fields are errors.

    Not globally ``strict``: FastAPI validates parsed JSON in Python mode, where strict mode
    would refuse JSON arrays for tuples. Strictness lives in the field types above instead
    (``FiniteFloat``, ``Count``, ``Flag``...): booleans are never numbers, strings never numbers.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)


class ResponseModel(BaseModel):
    """Base of every response body.

    ``request_id`` is not on the wire: the Python client (``client``) sets it from the
    response's ``X-Request-Id`` header, so that every result says which request it answers.
    """

    model_config = ConfigDict(extra="forbid")
    _request_id: str | None = PrivateAttr(default=None)

    @property
    def request_id(self) -> str | None:
        """The ``X-Request-Id`` of the response this came from (set by the client)."""
        return self._request_id


class RecordedResponse(ResponseModel):
    """Fields every recorded endpoint's response carries (SPEC §9)."""

    recording_id: str | None = Field(
        default=None,
        description="Id of this request's Rerun recording (32 hex digits, equal to the "
        "X-Recording-Id header); null when the recording was not kept.",
    )
    recording: RecordingState = Field(
        default="disabled",
        description="'kept': the .rrd will exist, complete; otherwise why not "
        "('dropped': spool over its cap, 'failed': disk or recorder fault, 'disabled').",
    )
