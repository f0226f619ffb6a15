"""What the generated OpenAPI says beyond the routes: how to authenticate.

Both forms of the API key are declared as security schemes (``bearer``: ``Authorization:
Bearer <key>``; ``api_key``: ``X-API-Key: <key>``), so Swagger UI shows *Authorize* and
generated clients send the key; every operation needs one of them, but the probes and the
documentation, which declare none (``security: []``). The schema is the same whether or not a
key is configured: without one, the key is simply not checked.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI

from service.middleware import OPEN_PATHS

SECURITY_SCHEMES = {
    "bearer": {
        "type": "http",
        "scheme": "bearer",
        "description": "ASRS_API_KEY as `Authorization: Bearer <key>`",
    },
    "api_key": {
        "type": "apiKey",
        "in": "header",
        "name": "X-API-Key",
        "description": "ASRS_API_KEY as `X-API-Key: <key>`",
    },
}


def document(app: FastAPI) -> None:
    """Make ``app.openapi()`` declare the security schemes and each operation's."""
    build = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is not None:
            return app.openapi_schema
        schema = build()
        schema.setdefault("components", {})["securitySchemes"] = SECURITY_SCHEMES
        schema["security"] = [{"bearer": []}, {"api_key": []}]
        for path, item in schema.get("paths", {}).items():
            if path in OPEN_PATHS:
                for operation in item.values():
                    operation["security"] = []
        app.openapi_schema = schema
        return schema

    app.openapi = openapi  # type: ignore[method-assign]
