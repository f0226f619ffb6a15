"""xxHash32 (Yann Collet's XXH32), compiled: the checksum of an ``.rrd`` stream's footer
(``service.recording.render.rrd``).

A module of its own, importing numpy and numba only: ``service.precompile`` imports every
kernel module to find its cache at every server start, and the renderer's modules import Rerun
and pyarrow (half a second).
"""

from __future__ import annotations

import numpy as np
from numba import njit

# uint64 everywhere (numba turns uint64 mixed with int64 into float64), masked to 32 bits
_U = np.uint64
_P1, _P2, _P3, _P4, _P5 = (
    _U(2654435761),
    _U(2246822519),
    _U(3266489917),
    _U(668265263),
    _U(374761393),
)
_MASK = _U(0xFFFFFFFF)
_S8, _S11, _S13, _S15, _S16 = _U(8), _U(11), _U(13), _U(15), _U(16)
_S17, _S24, _S32 = _U(17), _U(24), _U(32)


@njit(cache=True, nogil=True)
def _rotl(x, r):  # pragma: no cover - compiled
    return ((x << r) | (x >> (_S32 - r))) & _MASK


@njit(cache=True, nogil=True)
def _word(data, i):  # pragma: no cover - compiled
    return _U(data[i]) | _U(data[i + 1]) << _S8 | _U(data[i + 2]) << _S16 | _U(data[i + 3]) << _S24


@njit(cache=True, nogil=True)
def _round(acc, word):  # pragma: no cover - compiled
    return (_rotl((acc + word * _P2) & _MASK, _S13) * _P1) & _MASK


@njit(cache=True, nogil=True)
def xxh32(data, seed):  # pragma: no cover - compiled
    """xxHash32 (Yann Collet's XXH32) of ``data``, a uint8 array: the footer's checksum."""
    n = data.shape[0]
    s = _U(seed)
    i = 0
    if n >= 16:
        v1, v2 = (s + _P1 + _P2) & _MASK, (s + _P2) & _MASK
        v3, v4 = s, (s + _U(1 << 32) - _P1) & _MASK
        while i + 16 <= n:
            v1 = _round(v1, _word(data, i))
            v2 = _round(v2, _word(data, i + 4))
            v3 = _round(v3, _word(data, i + 8))
            v4 = _round(v4, _word(data, i + 12))
            i += 16
        h = _rotl(v1, _U(1)) + _rotl(v2, _U(7)) + _rotl(v3, _U(12)) + _rotl(v4, _U(18))
        h &= _MASK
    else:
        h = (s + _P5) & _MASK
    h = (h + _U(n)) & _MASK
    while i + 4 <= n:
        h = (_rotl((h + _word(data, i) * _P3) & _MASK, _S17) * _P4) & _MASK
        i += 4
    while i < n:
        h = (_rotl((h + _U(data[i]) * _P5) & _MASK, _S11) * _P1) & _MASK
        i += 1
    h = ((h ^ (h >> _S15)) * _P2) & _MASK
    h = ((h ^ (h >> _S13)) * _P3) & _MASK
    return h ^ (h >> _S16)
