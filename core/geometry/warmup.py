"""Compile (or load from numba's on-disk cache) every geometry kernel before the first request.

The kernels are ``@njit(cache=True)``: the first process on a machine compiles them (a few
seconds) and writes the machine code next to the sources (``__pycache__``); later processes load
it in milliseconds. The service calls :func:`warmup` in its lifespan, so no request pays for
compilation, and the test suite calls it once per session.
"""

from __future__ import annotations

import time

import numpy as np

from core.geometry import _kernels as _k
from core.geometry.body import Body
from core.geometry.gjk import _distance_general, distance
from core.geometry.packing import pack_bodies, pack_many
from core.geometry.scene import scene_distance
from core.geometry.shapes import Box, Capsule, Circle, Cone, ConvexHull, Cylinder, Polygon, Sphere

_done = False


def warmup() -> float:
    """Run each kernel once on every type signature the public API uses.

    Returns
    -------
    float
        Seconds taken (compilation or cache loading included; near 0 on a second call).
    """
    global _done
    t0 = time.perf_counter()
    shapes = [
        Sphere(0.5),
        Box([0.5, 0.4, 0.3]),
        Cylinder(0.3, 0.5),
        Cone(0.3, 0.5),
        Capsule(0.2, 0.4),
        ConvexHull(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])),
        Polygon(np.array([[0, 0], [1, 0], [0, 1.0]])),
        Circle(0.5),
    ]
    q = np.array([0.1, 0.2, 0.3, 0.9])
    lin = np.array([[1.0, 0.2, 0.0], [0.0, 1.5, 0.0], [0.0, 0.0, 0.7]])
    bodies = [Body(s, np.zeros(3), q) for s in shapes]
    bodies.append(Body(shapes[0], np.zeros(2), None, lin, 0.01))
    for s in shapes:
        s.support(np.array([1.0, 0.5, 0.2]))
    for b in bodies:
        b.support(np.array([1.0, 0.5, 0.2]))
    other = Body(shapes[1], np.array([0.3, 0.1, 0.2]))
    far = Body(shapes[1], np.array([3.0, 0.1, 0.2]))
    for b in bodies:
        for c in (other, far):
            distance(b, c)
            distance(c, b, penetration=False)
            _distance_general(b, c)
    scene_distance(bodies[0], bodies)
    scene_distance(bodies[1], bodies, max_distance=0.1)
    packed = pack_bodies(
        [0, 5],
        [[0.5, 0, 0, 0], [0, 0, 0, 0]],
        [[0.0, 0, 0], [1, 0, 0]],
        [q, q],
        linear=[lin, lin],
        has_linear=[True, False],
        margins=[0.0, 0.1],
        vertices=[[0.0, 0, 0], [1, 0, 0]],
        vertex_counts=[0, 2],
    )
    scene_distance(bodies[0], packed)
    # From now on a call with other argument types raises TypeError (the callers convert and
    # retry) instead of compiling a new specialisation in the middle of a request.
    kernels = (_k.pack_rigid, _k.pack_vertices, _k.pack_full, _k.pair, _k.pair_nv, _k.scene)
    for kernel in (*kernels, pack_many):
        kernel.disable_compile()
    _done = True
    return time.perf_counter() - t0


def is_warm() -> bool:
    """True once :func:`warmup` has run in this process."""
    return _done
