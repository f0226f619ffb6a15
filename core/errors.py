"""Typed domain errors raised by ``core``; the service maps them to HTTP in one table.

::

    DomainError              a request the algorithms cannot answer
    ├── InvalidInput         a precondition the wire schema cannot express
    │                        (degenerate hull, mismatched axis counts, a location off the rack)
    └── Infeasible           valid input, but no solution meets the limits
                             (a duration too short for the velocity and acceleration limits)

Each error carries ``loc``, the path of the offending field inside the request body (as in
FastAPI's validation errors: ``("jobs", 2, "location", 0)``), and a message that names the
quantity, its value and the bound, in SI units (see ``core.conventions``). Core never knows about
status codes.
"""

from __future__ import annotations

from collections.abc import Sequence


class DomainError(Exception):
    """Base of all errors raised by ``core`` for a request it cannot answer.

    Parameters
    ----------
    message : str
        Human-readable; names the field, the value and the bound.
    loc : sequence of str or int, optional
        Path of the offending field in the request body; empty when it concerns the whole body.
    """

    #: Machine-readable kind, used as the ``type`` of the HTTP error entry.
    type: str = "domain_error"

    def __init__(self, message: str, *, loc: Sequence[str | int] = ()) -> None:
        super().__init__(message)
        self.message = message
        self.loc: tuple[str | int, ...] = tuple(loc)

    def __str__(self) -> str:
        return self.message


class InvalidInput(DomainError):
    """The input breaks a precondition that the schema cannot express."""

    type = "invalid_input"


class Infeasible(DomainError):
    """The input is valid, but no solution meets the given limits."""

    type = "infeasible"
