"""Fuzz every operation of the OpenAPI schema: no input, valid or not, may produce a 500.

schemathesis generates bodies from the schema itself (positive cases) and bodies that break it
(negative cases: wrong types, out-of-range numbers, missing fields); every response must be
below 500, have a status the operation documents, and conform to the documented responses
(schema and content type).
"""

from __future__ import annotations

import tempfile

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import (
    content_type_conformance,
    negative_data_rejection,
    not_a_server_error,
    response_schema_conformance,
    status_code_conformance,
)

from service import precompile
from service.app import create_app
from service.settings import Settings

_recordings = tempfile.TemporaryDirectory(prefix="asrs-fuzz-")  # removed at exit
_app = create_app(Settings(recordings_dir=_recordings.name, recording_enabled=False, warmup=False))
schema = schemathesis.openapi.from_asgi("/openapi.json", _app)


@pytest.fixture(scope="module", autouse=True)
def _kernels_compiled():
    """Every kernel compiled (or loaded from numba's cache) before the first case: the app runs
    without its background warm-up, and a case must not spend its read timeout compiling."""
    precompile.compile_all()


@pytest.mark.slow
@schema.parametrize()
@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_server_errors(case):
    case.call_and_validate(
        checks=[
            not_a_server_error,
            status_code_conformance,
            content_type_conformance,
            response_schema_conformance,
            negative_data_rejection,
        ]
    )
