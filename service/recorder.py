"""Placeholder recorder: replaced by the durable spool + single writer (issue 5)."""

from __future__ import annotations

from typing import Any

from service.settings import Settings


class Recorder:
    """Hands each request's data to the recording writer.

    ``submit`` returns the recording state for the response: ``"kept"``, ``"dropped"``,
    ``"failed"`` or ``"disabled"``.
    """

    def __init__(self, settings: Settings) -> None:
        self.settings = settings

    def start(self) -> None:
        pass

    def stop(self) -> None:
        pass

    def ready(self) -> tuple[bool, str]:
        return True, "disabled"

    def submit(
        self, endpoint: str, request_id: str, request: dict[str, Any], response: dict[str, Any]
    ) -> str:
        return "disabled"
