"""The one place that reads ``.rrd`` files back (rerun-sdk is pinned: this API moves).

``rerun.chunk.RrdReader(path).stream().to_chunks()`` (rerun-sdk 0.41): each chunk has an
``entity_path`` and ``to_record_batch()`` (pyarrow) with columns named ``Archetype:field``
(e.g. ``Scalars:scalars``) and one column per timeline (``t``: durations, int64 ns).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rerun.chunk import RrdReader


@dataclass
class Recording:
    """What a test needs from a recording: stores, entity paths and column values."""

    path: Path
    complete: bool
    application_id: str
    recording_id: str
    blueprints: int
    static: dict[str, dict[str, list[Any]]] = field(default_factory=dict)
    temporal: dict[str, list[Any]] = field(default_factory=dict)  # entity -> record batches

    @property
    def entities(self) -> set[str]:
        return set(self.static) | set(self.temporal)

    def value(self, entity: str, column: str) -> Any:
        """The static value of ``column`` on ``entity`` (the list of its instances)."""
        return self.static[entity][column]

    def text(self, entity: str) -> str:
        return self.value(entity, "TextDocument:text")[0]

    def series(self, entity: str, column: str = "Scalars:scalars") -> tuple[np.ndarray, list]:
        """``(t [s], values)`` of a temporal entity on the ``t`` timeline, in logged order."""
        ts: list[np.ndarray] = []
        values: list[Any] = []
        for batch in self.temporal[entity]:
            if column not in batch.schema.names:
                continue
            ts.append(batch.column("t").cast("int64").to_numpy() / 1e9)
            values.extend(batch.column(column).to_pylist())
        return np.concatenate(ts) if ts else np.array([]), values

    def scalars(self, entity: str) -> tuple[np.ndarray, np.ndarray]:
        """``(t [s], values)`` with ``values[k, i]`` series ``i`` (e.g. axis i) at ``t[k]``."""
        t, values = self.series(entity)
        return t, np.array(values, dtype=np.float64).reshape(len(t), -1)


def read(path: str | Path) -> Recording:
    """Read a recording; ``complete`` is False when the file has no footer (cut short)."""
    path = Path(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        reader = RrdReader(path)
        stores = reader.recordings()
        blueprints = reader.blueprints()
        chunks = reader.stream().to_chunks()
    complete = not any("no footer" in str(w.message) for w in caught)
    out = Recording(
        path=path,
        complete=complete,
        application_id=stores[0].application_id,
        recording_id=stores[0].recording_id,
        blueprints=len(blueprints),
    )
    for chunk in chunks:
        batch = chunk.to_record_batch()
        if chunk.is_static:
            cols = out.static.setdefault(chunk.entity_path, {})
            for name in batch.schema.names:
                if not name.startswith("rerun.controls"):
                    cols[name] = batch.column(name).to_pylist()[-1]
        else:
            out.temporal.setdefault(chunk.entity_path, []).append(batch)
    return out


def is_complete(path: str | Path) -> bool:
    """True when the reader opens the file and finds its footer."""
    try:
        return read(path).complete
    except Exception:
        return False
