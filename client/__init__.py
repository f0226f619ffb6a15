"""A typed Python client of asrs-motion: the wire models in, the wire models out.

::

    from client import Client
    from schemas.plan import PlanRequest

    with Client("http://127.0.0.1:8000") as api:
        plan = api.plan(PlanRequest(current_position=[0, 0], target_position=[10, 4],
                                    max_velocity=[2, 1], max_acceleration=[1, 1]))
        print(plan.duration, plan.request_id, plan.recording_id)
        api.download_recording(plan.recording_id, "plan.rrd")

:class:`Client` (blocking) and :class:`AsyncClient` (``await api.plan(...)``) have one method per
endpoint, taking the ``schemas`` request model (or a plain dict, validated by it) and returning
the response model. Every result carries ``request_id``; every failure is an :class:`ApiError`
with FastAPI's ``detail`` list, the status and the request id. The client imports httpx, pydantic
and ``schemas`` only: it runs where the service's own dependencies (numba, Rerun, FastAPI) are
not installed (``pip install asrs-motion``; the service is ``asrs-motion[server]``).
"""

from client.aio import AsyncClient
from client.errors import ApiError
from client.policy import RetryPolicy
from client.sync import Client

__all__ = ["ApiError", "AsyncClient", "Client", "RetryPolicy"]
