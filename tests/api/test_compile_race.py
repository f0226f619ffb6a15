"""A request that waited for numba's compiler lock while the warm-up compiled its kernel.

numba checks whether compilation is disabled before it looks for an existing overload: the
request, let in once the warm-up has compiled the kernel and disabled compilation
(``core.geometry.warmup``), gets ``RuntimeError("compilation disabled")``, although what it
needs is there. The routes call ``service.routes.recorded.compute``, which calls again.
Here with a real dispatcher, the real lock and the real order of events.
"""

from __future__ import annotations

import sys
import threading
from types import SimpleNamespace

import pytest
from numba import njit
from numba.core.compiler_lock import global_compiler_lock

from service.routes.recorded import compute
from tests.pg import wait_for


def _waiting_for_the_lock(thread: threading.Thread) -> bool:
    """``thread`` is inside numba's compile, blocked on the compiler lock."""
    frame = sys._current_frames().get(thread.ident)
    while frame is not None:
        if frame.f_code.co_name == "compile" and "dispatcher" in frame.f_code.co_filename:
            return True
        frame = frame.f_back
    return False


def _race(call) -> list:
    """Run ``call`` in a thread that must wait for the compiler lock while the "warm-up"
    (this thread) compiles the kernel and disables compilation; what the thread got."""

    @njit
    def kernel(x):  # pragma: no cover - compiled
        return x + 1.0

    outcome: list = []

    def request() -> None:
        try:
            outcome.append(call(kernel))
        except Exception as exc:
            outcome.append(exc)

    with global_compiler_lock:  # the warm-up compiling
        thread = threading.Thread(target=request)
        thread.start()
        wait_for(lambda: _waiting_for_the_lock(thread), 30, "the request at numba's lock")
        kernel.compile("float64(float64)")
        kernel.disable_compile()
    thread.join(30)
    return outcome


def test_numba_refuses_a_request_that_waited_for_the_warm_up():
    (outcome,) = _race(lambda kernel: kernel(1.0))
    assert isinstance(outcome, RuntimeError) and str(outcome) == "compilation disabled"


def test_the_route_computes_again_and_answers():
    def call(kernel):
        endpoint = SimpleNamespace(compute=lambda body, warehouse: kernel(body))
        return compute(endpoint, 1.0, None)

    assert _race(call) == [2.0]


def test_other_runtime_errors_are_not_retried():
    calls = []

    def broken(body, warehouse):
        calls.append(body)
        raise RuntimeError("something else")

    with pytest.raises(RuntimeError, match="something else"):
        compute(SimpleNamespace(compute=broken), 1, None)
    assert calls == [1]
