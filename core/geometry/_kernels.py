"""Compiled kernels (numba, ``cache=True``): support maps, GJK, EPA, closed forms, scene loop.

Private module: the public API is ``core.geometry`` (``Body``, ``distance``, ``scene_distance``).
Everything here works on *packed rows*: one float64 array of ``ROW`` entries per posed body,
written once by :func:`pack_rigid` or :func:`pack_full` when a ``Body`` is built, plus the
shape's ``(N, 3)`` vertex array (empty for non-polytopes). Layout (indices are module constants):

=========  ====================================================================================
index      content
=========  ====================================================================================
KIND       support kind of the *core* (``K_*``): the shape the GJK sees
RAD        world radius added to the core (sphere/capsule radius under a similarity, + margin)
P0..P3     core parameters (box half extents; radius, half length; ...), local frame [m]
NV, VOFF   hull: vertex count and offset of its first vertex in the vertex array
M          ``world_from_local`` linear part ``R @ L``, row-major (9)
T          position [m] (3)
LO, HI     world AABB of the inflated body, padded by a few ulps (3 + 3)
Q          normalised quaternion, ``(x, y, z, w)`` (4)
SCALE      ``s`` when ``M`` is a similarity (``M^T M = s² I``), else 0
SIZE       half diagonal of the AABB [m] (sets the scale of round-off thresholds)
=========  ====================================================================================

Spheres and capsules (and any shape with a margin) are split into a *core* (point, segment or
the bare shape) and a radius: GJK and EPA run on the cores, where they terminate exactly for
points, segments and polytopes, and the radius is added analytically. That is how sphere and
capsule pairs reach 1e-12 instead of the ~1e-6 that GJK on a round support map gives in a few
dozen iterations (the same split as coal's swept-sphere radius and Jolt's convex radius).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_JIT = {"cache": True, "nogil": True, "error_model": "numpy", "boundscheck": False}

# ---- packed row layout ----------------------------------------------------------------------
KIND = 0
RAD = 1
P0 = 2
P1 = 3
P2 = 4
P3 = 5
NV = 6
VOFF = 7
M = 8
T = 17
LO = 20
HI = 23
Q = 26
SCALE = 30
SIZE = 31
ROW = 32

# ---- support kinds of the core --------------------------------------------------------------
K_POINT = 0  # sphere core (under a similarity)
K_BOX = 1
K_CYLINDER = 2
K_CONE = 3
K_SEGMENT = 4  # capsule core (under a similarity); P0 = half length
K_HULL = 5  # hull and polygon
K_DISK = 6  # circle
K_ELLIPSOID = 7  # sphere under a non-similar linear map; P0 = radius
K_CAPSULE = 8  # capsule under a non-similar linear map; P0 = radius, P1 = half length

# ---- shape codes (``core.geometry.shapes.S_*``) ---------------------------------------------
S_SPHERE = 0
S_BOX = 1
S_CYLINDER = 2
S_CONE = 3
S_CAPSULE = 4
S_HULL = 5
S_POLYGON = 6
S_CIRCLE = 7

# ---- result array layout --------------------------------------------------------------------
O_DIST = 0
O_DEPTH = 1
O_WA = 2
O_WB = 5
O_N = 8
O_ITER = 11
O_STATUS = 12
O_COLL = 13
O_GJK_IT = 14
O_EPA_IT = 15
OUT = 16

ST_CONVERGED = 0
ST_MAX_ITER = 1
ST_DEGENERATE = 2

F_PENETRATION = 1
F_NO_FAST_PATHS = 2

_EPS = 2.220446049250313e-16
#: Relative size of the floating-point noise floor: distances below ``_NOISE * scale`` (scale =
#: coordinates + body sizes, [m]) are indistinguishable from contact in double precision.
_NOISE = 32.0 * _EPS
#: Relative threshold below which the Minkowski difference counts as flat / collinear / a point.
_FLAT_REL = 1e-12
#: Core distances below ``_TOUCH_REL`` times the bodies' size take the normal from EPA: the
#: direction of v is then ~1e-16 / |v| rad off, over 1e-8 rad.
_TOUCH_REL = 1e-8

# ---- pack ------------------------------------------------------------------------------------


@njit(**_JIT)
def pack_rigid(row, position, quat, margin):
    """``pack_full`` for a shape without vertices and without a linear map (the common case,
    with fewer arguments to unbox)."""
    return _pack_core(row, np.empty((0, 3)), position, quat, np.empty((3, 3)), False, margin)


@njit(**_JIT)
def pack_vertices(row, verts, position, quat, margin):
    """``pack_full`` for a hull or polygon without a linear map."""
    return _pack_core(row, verts, position, quat, np.empty((3, 3)), False, margin)


@njit(**_JIT)
def pack_full(row, verts, position, quat, linear, has_linear, margin):
    """Validate a pose and complete the packed row (see ``_pack_core``)."""
    return _pack_core(row, verts, position, quat, linear, has_linear, margin)


@njit(**_JIT)
def _pack_core(row, verts, position, quat, linear, has_linear, margin):
    """Validate a pose and complete the packed row in place.

    On entry ``row`` is the shape's template: ``row[KIND]`` = shape code (``S_*``),
    ``row[P0:P3+1]`` = its parameters, ``row[NV]`` = its vertex count. Returns 0, or the bad
    field: 1 position, 2 quat_xyzw, 3 linear, 4 margin, 5 mapped shape too large.
    """
    code = int(row[KIND])
    p0, p1 = row[P0], row[P1]
    npos = position.shape[0]
    if npos != 3 and npos != 2:
        return 1
    if quat.shape[0] != 4:
        return 2
    for i in range(npos):
        if not abs(position[i]) <= 1e6:
            return 1
    if not (margin >= 0.0 and margin <= 1e6):
        return 4
    qx, qy, qz, qw = quat[0], quat[1], quat[2], quat[3]
    qn = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if not (qn >= 1e-9 and qn <= 1e300):
        return 2
    qx /= qn
    qy /= qn
    qz /= qn
    qw /= qn
    r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    r01 = 2.0 * (qx * qy - qz * qw)
    r02 = 2.0 * (qx * qz + qy * qw)
    r10 = 2.0 * (qx * qy + qz * qw)
    r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    r12 = 2.0 * (qy * qz - qx * qw)
    r20 = 2.0 * (qx * qz - qy * qw)
    r21 = 2.0 * (qy * qz + qx * qw)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    scale = 1.0
    if has_linear:
        for i in range(3):
            for j in range(3):
                if not abs(linear[i, j]) <= 1e6:
                    return 3
        for i in range(3):
            a0 = linear[0, i]
            a1 = linear[1, i]
            a2 = linear[2, i]
            row[M + i] = r00 * a0 + r01 * a1 + r02 * a2
            row[M + 3 + i] = r10 * a0 + r11 * a1 + r12 * a2
            row[M + 6 + i] = r20 * a0 + r21 * a1 + r22 * a2
        # singular: |det| small against the product of the column norms (Hadamard's bound)
        c0 = math.sqrt(linear[0, 0] ** 2 + linear[1, 0] ** 2 + linear[2, 0] ** 2)
        c1 = math.sqrt(linear[0, 1] ** 2 + linear[1, 1] ** 2 + linear[2, 1] ** 2)
        c2 = math.sqrt(linear[0, 2] ** 2 + linear[1, 2] ** 2 + linear[2, 2] ** 2)
        det = (
            linear[0, 0] * (linear[1, 1] * linear[2, 2] - linear[1, 2] * linear[2, 1])
            - linear[0, 1] * (linear[1, 0] * linear[2, 2] - linear[1, 2] * linear[2, 0])
            + linear[0, 2] * (linear[1, 0] * linear[2, 1] - linear[1, 1] * linear[2, 0])
        )
        if not abs(det) > 1e-12 * c0 * c1 * c2:
            return 3
        # similarity test on G = M^T M = L^T L
        g = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                g[i, j] = (
                    linear[0, i] * linear[0, j]
                    + linear[1, i] * linear[1, j]
                    + linear[2, i] * linear[2, j]
                )
        s2 = (g[0, 0] + g[1, 1] + g[2, 2]) / 3.0
        dev = 0.0
        for i in range(3):
            for j in range(3):
                e = g[i, j] - (s2 if i == j else 0.0)
                dev = max(dev, abs(e))
        scale = math.sqrt(s2) if dev <= 1e-12 * s2 else 0.0
    else:
        row[M + 0] = r00
        row[M + 1] = r01
        row[M + 2] = r02
        row[M + 3] = r10
        row[M + 4] = r11
        row[M + 5] = r12
        row[M + 6] = r20
        row[M + 7] = r21
        row[M + 8] = r22
    row[T] = position[0]
    row[T + 1] = position[1]
    row[T + 2] = position[2] if npos == 3 else 0.0
    row[Q] = qx
    row[Q + 1] = qy
    row[Q + 2] = qz
    row[Q + 3] = qw
    row[SCALE] = scale
    row[VOFF] = 0.0
    rad = margin
    if code == S_SPHERE:
        if scale > 0.0:
            row[KIND] = K_POINT
            rad += p0 * scale
        else:
            row[KIND] = K_ELLIPSOID
    elif code == S_CAPSULE:
        if scale > 0.0:
            row[KIND] = K_SEGMENT
            row[P0] = p1
            rad += p0 * scale
        else:
            row[KIND] = K_CAPSULE
    elif code == S_BOX:
        row[KIND] = K_BOX
    elif code == S_CYLINDER:
        row[KIND] = K_CYLINDER
    elif code == S_CONE:
        row[KIND] = K_CONE
    elif code == S_HULL or code == S_POLYGON:
        row[KIND] = K_HULL
    else:
        row[KIND] = K_DISK
    row[RAD] = rad
    # Exact AABB in closed form (the support of the mapped core along +-e_i), padded by a few
    # ulps of its coordinates. For a disk of radius r mapped by M, the extent along e_i is
    # r * |(M_i0, M_i1)|; for a ball, r * |M_i|.
    half2 = 0.0
    kind = int(row[KIND])
    r0, r1, r2 = row[P0], row[P1], row[P2]
    nv = verts.shape[0] if kind == K_HULL else 0
    for i in range(3):
        m0, m1, m2 = row[M + 3 * i], row[M + 3 * i + 1], row[M + 3 * i + 2]
        c = row[T + i]
        if kind == K_BOX:
            hi = c + abs(m0) * r0 + abs(m1) * r1 + abs(m2) * r2
            lo = 2.0 * c - hi
        elif kind == K_POINT:
            hi = c
            lo = c
        elif kind == K_SEGMENT:
            hi = c + abs(m2) * r0
            lo = 2.0 * c - hi
        elif kind == K_CYLINDER:
            hi = c + abs(m2) * r1 + r0 * math.sqrt(m0 * m0 + m1 * m1)
            lo = 2.0 * c - hi
        elif kind == K_DISK:
            hi = c + r0 * math.sqrt(m0 * m0 + m1 * m1)
            lo = 2.0 * c - hi
        elif kind == K_CONE:
            apex = c + m2 * r1
            base = c - m2 * r1
            rim = r0 * math.sqrt(m0 * m0 + m1 * m1)
            hi = max(apex, base + rim)
            lo = min(apex, base - rim)
        elif kind == K_ELLIPSOID or kind == K_CAPSULE:
            hl = r1 if kind == K_CAPSULE else 0.0
            hi = c + abs(m2) * hl + r0 * math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
            lo = 2.0 * c - hi
        else:  # hull: one pass over the mapped vertices
            hi = -np.inf
            lo = np.inf
            for j in range(nv):
                x = m0 * verts[j, 0] + m1 * verts[j, 1] + m2 * verts[j, 2]
                hi = max(hi, x)
                lo = min(lo, x)
            hi += c
            lo += c
        hi += rad
        lo -= rad
        pad = 8.0 * _EPS * (abs(hi) + abs(lo)) + 1e-300
        row[HI + i] = hi + pad
        row[LO + i] = lo - pad
        half2 += (0.5 * (hi - lo)) ** 2
    if not half2 <= 1e14:
        return 5
    row[SIZE] = math.sqrt(half2)
    return 0


@njit(**_JIT)
def _tup(r):
    """A packed row as a tuple (passed by value: no reference counting across calls)."""
    return (
        r[0],
        r[1],
        r[2],
        r[3],
        r[4],
        r[5],
        r[6],
        r[7],
        r[8],
        r[9],
        r[10],
        r[11],
        r[12],
        r[13],
        r[14],
        r[15],
        r[16],
        r[17],
        r[18],
        r[19],
        r[20],
        r[21],
        r[22],
        r[23],
        r[24],
        r[25],
        r[26],
        r[27],
        r[28],
        r[29],
        r[30],
        r[31],
    )


# ---- support maps -----------------------------------------------------------------------------


@njit(**_JIT)
def support_local(row, verts, dx, dy, dz):
    """Support point of the core in the local frame: argmax over the core of p·d."""
    kind = int(row[KIND])
    if kind == K_BOX:
        return (
            row[P0] if dx >= 0.0 else -row[P0],
            row[P1] if dy >= 0.0 else -row[P1],
            row[P2] if dz >= 0.0 else -row[P2],
        )
    if kind == K_POINT:
        return 0.0, 0.0, 0.0
    if kind == K_SEGMENT:
        return 0.0, 0.0, (row[P0] if dz >= 0.0 else -row[P0])
    if kind == K_HULL:
        off = int(row[VOFF])
        n = int(row[NV])
        best = -np.inf
        bi = off
        for i in range(off, off + n):
            v = verts[i, 0] * dx + verts[i, 1] * dy + verts[i, 2] * dz
            if v > best:
                best = v
                bi = i
        return verts[bi, 0], verts[bi, 1], verts[bi, 2]
    if kind == K_CYLINDER:
        r = row[P0]
        h = row[P1]
        s = math.sqrt(dx * dx + dy * dy)
        z = h if dz >= 0.0 else -h
        if s > 0.0:
            return r * dx / s, r * dy / s, z
        return 0.0, 0.0, z
    if kind == K_CONE:
        r = row[P0]
        h = row[P1]
        s = math.sqrt(dx * dx + dy * dy)
        # apex value h*dz against the base rim value r*s - h*dz
        if r * s - h * dz > h * dz:
            if s > 0.0:
                return r * dx / s, r * dy / s, -h
            return 0.0, 0.0, -h
        return 0.0, 0.0, h
    if kind == K_DISK:
        r = row[P0]
        s = math.sqrt(dx * dx + dy * dy)
        if s > 0.0:
            return r * dx / s, r * dy / s, 0.0
        return 0.0, 0.0, 0.0
    # K_ELLIPSOID and K_CAPSULE: a ball of radius P0 (around the segment of half length P1)
    r = row[P0]
    s = math.sqrt(dx * dx + dy * dy + dz * dz)
    zc = 0.0
    if kind == K_CAPSULE:
        zc = row[P1] if dz >= 0.0 else -row[P1]
    if s > 0.0:
        return r * dx / s, r * dy / s, zc + r * dz / s
    return 0.0, 0.0, zc


@njit(**_JIT)
def support_world(row, verts, dx, dy, dz):
    """Support point of the posed core in the world frame: ``M s(M^T d) + t``."""
    lx = row[M] * dx + row[M + 3] * dy + row[M + 6] * dz
    ly = row[M + 1] * dx + row[M + 4] * dy + row[M + 7] * dz
    lz = row[M + 2] * dx + row[M + 5] * dy + row[M + 8] * dz
    px, py, pz = support_local(row, verts, lx, ly, lz)
    return (
        row[M] * px + row[M + 1] * py + row[M + 2] * pz + row[T],
        row[M + 3] * px + row[M + 4] * py + row[M + 5] * pz + row[T + 1],
        row[M + 6] * px + row[M + 7] * py + row[M + 8] * pz + row[T + 2],
    )


# For the GJK and EPA loops: support_world with support_local inlined in numba's IR (a call
# boundary costs more than the support itself: the row tuple is copied and the vertex array
# reference-counted at every call). Only there: inlined at each of the six call sites in
# gjk and epa as well, the kernels took twice as long to compile (44 vs 22 s with an empty
# cache) and ran no faster (bench_distance: every row within its noise). (With numba's JIT
# disabled, NUMBA_DISABLE_JIT=1 as in service.interpreter, njit returns the function itself.)
_support_local_inl = njit(inline="always", **_JIT)(getattr(support_local, "py_func", support_local))


@njit(**_JIT)
def _support_world_inl(row, verts, dx, dy, dz):
    lx = row[M] * dx + row[M + 3] * dy + row[M + 6] * dz
    ly = row[M + 1] * dx + row[M + 4] * dy + row[M + 7] * dz
    lz = row[M + 2] * dx + row[M + 5] * dy + row[M + 8] * dz
    px, py, pz = _support_local_inl(row, verts, lx, ly, lz)
    return (
        row[M] * px + row[M + 1] * py + row[M + 2] * pz + row[T],
        row[M + 3] * px + row[M + 4] * py + row[M + 5] * pz + row[T + 1],
        row[M + 6] * px + row[M + 7] * py + row[M + 8] * pz + row[T + 2],
    )


@njit(**_JIT)
def body_support(row, verts, d):
    """Support point of the whole inflated body in the world frame (for ``Body.support``)."""
    out = np.empty(3)
    px, py, pz = support_world(_tup(row), verts, d[0], d[1], d[2])
    n = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    r = row[RAD] / n if n > 0.0 else 0.0
    out[0] = px + r * d[0]
    out[1] = py + r * d[1]
    out[2] = pz + r * d[2]
    return out


@njit(**_JIT)
def shape_support(code, params, verts, d):
    """Support point of a bare shape in its local frame (for ``Shape.support``)."""
    row = np.zeros(ROW)
    row[M] = 1.0
    row[M + 4] = 1.0
    row[M + 8] = 1.0
    row[P0] = params[0]
    row[P1] = params[1]
    row[P2] = params[2]
    rad = 0.0
    if code == S_SPHERE:
        row[KIND] = K_POINT
        rad = params[0]
    elif code == S_CAPSULE:
        row[KIND] = K_SEGMENT
        row[P0] = params[1]
        rad = params[0]
    elif code == S_BOX:
        row[KIND] = K_BOX
    elif code == S_CYLINDER:
        row[KIND] = K_CYLINDER
    elif code == S_CONE:
        row[KIND] = K_CONE
    elif code == S_CIRCLE:
        row[KIND] = K_DISK
    else:
        row[KIND] = K_HULL
        row[NV] = verts.shape[0]
    row[RAD] = rad
    return body_support(row, verts, d)


# ---- signed-volumes sub-algorithm (Montanari, Petrinic & Barbieri 2017) -------------------------
# Pure scalar functions (points as coordinates, results as tuples): no array crosses a call, so
# numba emits no reference counting on the hot path. Each returns the bit mask of the input
# points that support the closest point to the origin, and the barycentric weights.


@njit(**_JIT)
def _s1d(p1x, p1y, p1z, p2x, p2y, p2z):
    """Closest point to the origin on the segment ``P1 P2``: the seed paper's eqs (2)-(6).

    ``P = P1 + u (P2 - P1)`` (eq 2) with ``(0 - P)·(P2 - P1) = 0`` (eqs 3-4) gives
    ``u = (|P1|² - P1·P2) / |P2 - P1|²`` (eq 5), here in 3-D and evaluated as the equal
    ``-P1·(P2 - P1) / |P2 - P1|²``, which does not cancel when ``P1 ≈ P2``. ``u`` is clamped to
    ``[0, 1]``: outside it the closest point is an end point and the other point is dropped.
    Returns ``(mask, l1, l2)``, bit 0 for ``P1``, bit 1 for ``P2``.
    """
    ex = p2x - p1x
    ey = p2y - p1y
    ez = p2z - p1z
    ee = ex * ex + ey * ey + ez * ez
    u = -(p1x * ex + p1y * ey + p1z * ez) / ee if ee > 0.0 else 1.0
    if u >= 1.0:
        return 2, 0.0, 1.0
    if not u > 0.0:
        return 1, 1.0, 0.0
    return 3, 1.0 - u, u


@njit(**_JIT)
def _same_sign(a, b):
    return (a > 0.0 and b > 0.0) or (a < 0.0 and b < 0.0)


@njit(**_JIT)
def _d2_2(l1, l2, p1x, p1y, p1z, p2x, p2y, p2z):
    x = l1 * p1x + l2 * p2x
    y = l1 * p1y + l2 * p2y
    z = l1 * p1z + l2 * p2z
    return x * x + y * y + z * z


@njit(**_JIT)
def _s2d_edges(p1x, p1y, p1z, p2x, p2y, p2z, p3x, p3y, p3z, e23, e13, e12):
    """Best of the selected triangle edges (``e23``: edge P2P3, ...); returns mask, weights."""
    best = np.inf
    m = 0
    l1 = l2 = l3 = 0.0
    if e23:
        mm, a, b = _s1d(p2x, p2y, p2z, p3x, p3y, p3z)
        d2 = _d2_2(a, b, p2x, p2y, p2z, p3x, p3y, p3z)
        if d2 < best:
            best, m, l1, l2, l3 = d2, mm << 1, 0.0, a, b
    if e13:
        mm, a, b = _s1d(p1x, p1y, p1z, p3x, p3y, p3z)
        d2 = _d2_2(a, b, p1x, p1y, p1z, p3x, p3y, p3z)
        if d2 < best:
            best, m, l1, l2, l3 = d2, (mm & 1) | ((mm & 2) << 1), a, 0.0, b
    if e12:
        mm, a, b = _s1d(p1x, p1y, p1z, p2x, p2y, p2z)
        d2 = _d2_2(a, b, p1x, p1y, p1z, p2x, p2y, p2z)
        if d2 < best:
            best, m, l1, l2, l3 = d2, mm, a, b, 0.0
    return m, l1, l2, l3


@njit(**_JIT)
def _s2d(p1x, p1y, p1z, p2x, p2y, p2z, p3x, p3y, p3z):
    """Closest point on the triangle ``P1 P2 P3`` (signed areas, projected on the coordinate
    plane where the triangle's area is largest). Returns ``(mask, l1, l2, l3)``."""
    ux, uy, uz = p2x - p1x, p2y - p1y, p2z - p1z
    vx, vy, vz = p3x - p1x, p3y - p1y, p3z - p1z
    nx = uy * vz - uz * vy
    ny = uz * vx - ux * vz
    nz = ux * vy - uy * vx
    nn = nx * nx + ny * ny + nz * nz
    if not nn > 0.0:
        # collinear (or coincident) points: the closest point is on one of the edges
        return _s2d_edges(p1x, p1y, p1z, p2x, p2y, p2z, p3x, p3y, p3z, True, True, True)
    t = (p1x * nx + p1y * ny + p1z * nz) / nn
    px, py, pz = t * nx, t * ny, t * nz
    # 2-D coordinates on the axes (J+1, J+2) cyclic, J the axis of the largest |n_J|, so that
    # the projected signed areas add up to n_J.
    ax, ay, az = abs(nx), abs(ny), abs(nz)
    if ax >= ay and ax >= az:
        mu = nx
        a1, b1, a2, b2, a3, b3, pa, pb = p1y, p1z, p2y, p2z, p3y, p3z, py, pz
    elif ay >= az:
        mu = ny
        a1, b1, a2, b2, a3, b3, pa, pb = p1z, p1x, p2z, p2x, p3z, p3x, pz, px
    else:
        mu = nz
        a1, b1, a2, b2, a3, b3, pa, pb = p1x, p1y, p2x, p2y, p3x, p3y, px, py
    c1 = (a2 - pa) * (b3 - pb) - (b2 - pb) * (a3 - pa)  # area(p, P2, P3): weight of P1
    c2 = (a3 - pa) * (b1 - pb) - (b3 - pb) * (a1 - pa)  # area(p, P3, P1): weight of P2
    c3 = (a1 - pa) * (b2 - pb) - (b1 - pb) * (a2 - pa)  # area(p, P1, P2): weight of P3
    s1 = _same_sign(c1, mu)
    s2 = _same_sign(c2, mu)
    s3 = _same_sign(c3, mu)
    if s1 and s2 and s3:
        csum = c1 + c2 + c3
        return 7, c1 / csum, c2 / csum, c3 / csum
    return _s2d_edges(
        p1x, p1y, p1z, p2x, p2y, p2z, p3x, p3y, p3z, not s1, not s2, not s3
    )  # fmt: skip


@njit(**_JIT)
def _det3(ax, ay, az, bx, by, bz, cx, cy, cz):
    return ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)


@njit(**_JIT)
def _d2_3(l1, l2, l3, p1x, p1y, p1z, p2x, p2y, p2z, p3x, p3y, p3z):
    x = l1 * p1x + l2 * p2x + l3 * p3x
    y = l1 * p1y + l2 * p2y + l3 * p3y
    z = l1 * p1z + l2 * p2z + l3 * p3z
    return x * x + y * y + z * z


@njit(**_JIT)
def _s3d(p1x, p1y, p1z, p2x, p2y, p2z, p3x, p3y, p3z, p4x, p4y, p4z):
    """Closest point on the tetrahedron ``P1..P4`` (signed volumes); mask 15 = origin inside.
    Returns ``(mask, l1, l2, l3, l4)``."""
    e2x, e2y, e2z = p2x - p1x, p2y - p1y, p2z - p1z
    e3x, e3y, e3z = p3x - p1x, p3y - p1y, p3z - p1z
    e4x, e4y, e4z = p4x - p1x, p4y - p1y, p4z - p1z
    det = _det3(e2x, e2y, e2z, e3x, e3y, e3z, e4x, e4y, e4z)
    # weight of vertex q: volume of the tetrahedron with vertex q replaced by the origin
    c2 = _det3(-p1x, -p1y, -p1z, e3x, e3y, e3z, e4x, e4y, e4z)
    c3 = _det3(e2x, e2y, e2z, -p1x, -p1y, -p1z, e4x, e4y, e4z)
    c4 = _det3(e2x, e2y, e2z, e3x, e3y, e3z, -p1x, -p1y, -p1z)
    c1 = det - c2 - c3 - c4
    s1 = _same_sign(c1, det)
    s2 = _same_sign(c2, det)
    s3 = _same_sign(c3, det)
    s4 = _same_sign(c4, det)
    if det != 0.0 and s1 and s2 and s3 and s4:
        return 15, c1 / det, c2 / det, c3 / det, c4 / det
    flat = det == 0.0
    best = np.inf
    m = 0
    l1 = l2 = l3 = l4 = 0.0
    if flat or not s1:
        mm, a, b, c = _s2d(p2x, p2y, p2z, p3x, p3y, p3z, p4x, p4y, p4z)
        d2 = _d2_3(a, b, c, p2x, p2y, p2z, p3x, p3y, p3z, p4x, p4y, p4z)
        if d2 < best:
            best, m, l1, l2, l3, l4 = d2, mm << 1, 0.0, a, b, c
    if flat or not s2:
        mm, a, b, c = _s2d(p1x, p1y, p1z, p3x, p3y, p3z, p4x, p4y, p4z)
        d2 = _d2_3(a, b, c, p1x, p1y, p1z, p3x, p3y, p3z, p4x, p4y, p4z)
        if d2 < best:
            best, m, l1, l2, l3, l4 = d2, (mm & 1) | ((mm & 6) << 1), a, 0.0, b, c
    if flat or not s3:
        mm, a, b, c = _s2d(p1x, p1y, p1z, p2x, p2y, p2z, p4x, p4y, p4z)
        d2 = _d2_3(a, b, c, p1x, p1y, p1z, p2x, p2y, p2z, p4x, p4y, p4z)
        if d2 < best:
            best, m, l1, l2, l3, l4 = d2, (mm & 3) | ((mm & 4) << 1), a, b, 0.0, c
    if flat or not s4:
        mm, a, b, c = _s2d(p1x, p1y, p1z, p2x, p2y, p2z, p3x, p3y, p3z)
        d2 = _d2_3(a, b, c, p1x, p1y, p1z, p2x, p2y, p2z, p3x, p3y, p3z)
        if d2 < best:
            best, m, l1, l2, l3, l4 = d2, mm, a, b, c, 0.0
    return m, l1, l2, l3, l4


# ---- GJK ---------------------------------------------------------------------------------------


@njit(**_JIT)
def gjk(ra, va, rb, vb, tol, maxit, S, lam, res):
    """GJK on the cores (Gilbert, Johnson & Keerthi 1988) with the signed-volumes sub-algorithm.

    ``ra``, ``rb``: packed rows as tuples; ``va``, ``vb``: vertex arrays. ``S`` (4, 9) holds the
    simplex (Minkowski-difference point w = a - b, then a, then b), ``lam`` (4,) its weights.

    Terminates when the duality gap ``|v| - v·w/|v|`` (upper bound ``|v|`` minus the lower bound
    from the support point ``w``) is ``<= tol`` [m], when the origin is enclosed (``|v|`` below
    the round-off floor), when the support point repeats, or when ``|v|`` stops decreasing (a
    step that leaves ``|v|²`` unchanged to a few ulps is taken once; two in a row are a stall).

    Writes ``res[0] = |v|``, ``res[1] = status``, ``res[2] = iterations``, ``res[3] = 1`` when
    the cores intersect (touching included), ``res[4]`` = round-off floor [m]; returns the simplex
    size (``S``/``lam`` hold the closest point's support set).
    """
    ta0, ta1, ta2 = ra[T], ra[T + 1], ra[T + 2]
    tb0, tb1, tb2 = rb[T], rb[T + 1], rb[T + 2]
    floor = _NOISE * (
        abs(ta0) + abs(ta1) + abs(ta2) + abs(tb0) + abs(tb1) + abs(tb2) + ra[SIZE] + rb[SIZE]
    )
    floor2 = floor * floor
    dx, dy, dz = ta0 - tb0, ta1 - tb1, ta2 - tb2
    if dx == 0.0 and dy == 0.0 and dz == 0.0:
        dx = 1.0
    ax, ay, az = _support_world_inl(ra, va, -dx, -dy, -dz)
    bx, by, bz = _support_world_inl(rb, vb, dx, dy, dz)
    S[0, 0] = ax - bx
    S[0, 1] = ay - by
    S[0, 2] = az - bz
    S[0, 3] = ax
    S[0, 4] = ay
    S[0, 5] = az
    S[0, 6] = bx
    S[0, 7] = by
    S[0, 8] = bz
    n = 1
    lam[0] = 1.0
    lam[1] = 0.0
    lam[2] = 0.0
    lam[3] = 0.0
    vx, vy, vz = S[0, 0], S[0, 1], S[0, 2]
    vv = vx * vx + vy * vy + vz * vz
    status = ST_MAX_ITER
    inside = 0
    it = 0
    level = False  # the last step left |v|^2 unchanged
    while it < maxit:
        if vv <= floor2:
            inside = 1
            status = ST_CONVERGED
            break
        it += 1
        ax, ay, az = _support_world_inl(ra, va, -vx, -vy, -vz)
        bx, by, bz = _support_world_inl(rb, vb, vx, vy, vz)
        wx, wy, wz = ax - bx, ay - by, az - bz
        vw = vx * wx + vy * wy + vz * wz
        gap = vv - vw  # = |v| (|v| - lower bound)
        if gap <= tol * math.sqrt(vv) or gap <= 4.0 * _EPS * vv:
            status = ST_CONVERGED
            break
        dup = False
        for i in range(n):
            if S[i, 0] == wx and S[i, 1] == wy and S[i, 2] == wz:
                dup = True
        if dup:
            # The support point is already a vertex of the simplex: in exact arithmetic v is
            # then optimal (v·(w - v) >= 0). What is left of the gap is round-off in the
            # direction of v (relative error ~floor/|v|, times the extent of the difference).
            status = ST_CONVERGED
            break
        S[n, 0] = wx
        S[n, 1] = wy
        S[n, 2] = wz
        S[n, 3] = ax
        S[n, 4] = ay
        S[n, 5] = az
        S[n, 6] = bx
        S[n, 7] = by
        S[n, 8] = bz
        if n == 1:
            mask, l0, l1 = _s1d(S[0, 0], S[0, 1], S[0, 2], wx, wy, wz)
            l2 = l3 = 0.0
        elif n == 2:
            mask, l0, l1, l2 = _s2d(
                S[0, 0], S[0, 1], S[0, 2], S[1, 0], S[1, 1], S[1, 2], wx, wy, wz
            )  # fmt: skip
            l3 = 0.0
        else:
            mask, l0, l1, l2, l3 = _s3d(
                S[0, 0], S[0, 1], S[0, 2], S[1, 0], S[1, 1], S[1, 2],
                S[2, 0], S[2, 1], S[2, 2], wx, wy, wz,
            )  # fmt: skip
        nvx = (
            l0 * S[0, 0] + l1 * S[1, 0] + l2 * S[2, 0] + l3 * S[3, 0]
            if n == 3
            else (l0 * S[0, 0] + l1 * S[1, 0] + (l2 * S[2, 0] if n == 2 else 0.0))
        )
        nvy = (
            l0 * S[0, 1] + l1 * S[1, 1] + l2 * S[2, 1] + l3 * S[3, 1]
            if n == 3
            else (l0 * S[0, 1] + l1 * S[1, 1] + (l2 * S[2, 1] if n == 2 else 0.0))
        )
        nvz = (
            l0 * S[0, 2] + l1 * S[1, 2] + l2 * S[2, 2] + l3 * S[3, 2]
            if n == 3
            else (l0 * S[0, 2] + l1 * S[1, 2] + (l2 * S[2, 2] if n == 2 else 0.0))
        )
        nvv = nvx * nvx + nvy * nvy + nvz * nvz
        if mask == 15:
            inside = 1
            status = ST_CONVERGED
            n = 4
            lam[0], lam[1], lam[2], lam[3] = l0, l1, l2, l3
            vv = 0.0
            break
        if vv <= nvv <= vv * (1.0 + 4.0 * _EPS) and not level:
            # |v|^2 unchanged to a few ulps: a decrease below them (v turns by ~1e-8 rad or less),
            # while the gap measured with the old, tilted v can still be well above the
            # tolerance (a 2e-8 m capsule level over a disk's centre: 1.5e-8 m). The new
            # simplex is no worse to a few ulps; go on from it once, so that the gap is
            # measured with the better direction. Two such steps in a row are a stall, as below.
            level = True
        elif not nvv < vv:
            # No decrease: round-off has the last word; keep the previous simplex (better, or
            # as good to a few ulps after a level step).
            # |v| is still an upper bound of the distance; the lower bound v·w/|v| is only as
            # good as the direction of v, whose round-off is ~floor/|v| (radians), times the
            # extent of the Minkowski difference. Within that, the result is as exact as double
            # precision allows; beyond it, report the stall.
            lv = math.sqrt(vv)
            noise = (ra[SIZE] + rb[SIZE]) * floor / max(lv, floor) + floor
            status = ST_CONVERGED if gap <= (tol + noise) * lv else ST_DEGENERATE
            break
        else:
            level = False
        # compact the simplex to the support set
        ls = (l0, l1, l2, l3)
        m = 0
        for i in range(n + 1):
            if mask & (1 << i):
                if m != i:
                    for c in range(9):
                        S[m, c] = S[i, c]
                lam[m] = ls[i]
                m += 1
        for i in range(m, 4):
            lam[i] = 0.0
        n = m
        vx, vy, vz, vv = nvx, nvy, nvz, nvv
    if not inside and vv <= floor2:
        inside = 1
    res[0] = math.sqrt(vv)
    res[1] = status
    res[2] = it
    res[3] = inside
    res[4] = floor
    return n


@njit(**_JIT)
def _witnesses(S, lam, n, out):
    """``out[O_WA:]``, ``out[O_WB:]`` = the barycentric combinations of the simplex supports."""
    for c in range(3):
        wa = 0.0
        wb = 0.0
        for i in range(n):
            wa += lam[i] * S[i, 3 + c]
            wb += lam[i] * S[i, 6 + c]
        out[O_WA + c] = wa
        out[O_WB + c] = wb


# ---- EPA ---------------------------------------------------------------------------------------


@njit(**_JIT)
def _face_plane(V, fv, fn, f, ref_normal_face):
    """Unit normal and plane offset of face ``f``; a zero-area face borrows the normal of
    ``ref_normal_face`` (its neighbour) and gets offset +inf so it is never the closest."""
    i, j, k = fv[f, 0], fv[f, 1], fv[f, 2]
    ux, uy, uz = V[j, 0] - V[i, 0], V[j, 1] - V[i, 1], V[j, 2] - V[i, 2]
    wx, wy, wz = V[k, 0] - V[i, 0], V[k, 1] - V[i, 1], V[k, 2] - V[i, 2]
    nx = uy * wz - uz * wy
    ny = uz * wx - ux * wz
    nz = ux * wy - uy * wx
    ln = math.sqrt(nx * nx + ny * ny + nz * nz)
    scale = (ux * ux + uy * uy + uz * uz) + (wx * wx + wy * wy + wz * wz)
    if ln > 1e-14 * scale and ln > 0.0:
        nx /= ln
        ny /= ln
        nz /= ln
        fn[f, 0] = nx
        fn[f, 1] = ny
        fn[f, 2] = nz
        # mean of the three offsets: symmetric in the vertices
        fn[f, 3] = (
            nx * (V[i, 0] + V[j, 0] + V[k, 0])
            + ny * (V[i, 1] + V[j, 1] + V[k, 1])
            + nz * (V[i, 2] + V[j, 2] + V[k, 2])
        ) / 3.0
        return True
    g = ref_normal_face
    fn[f, 0] = fn[g, 0] if g >= 0 else 0.0
    fn[f, 1] = fn[g, 1] if g >= 0 else 0.0
    fn[f, 2] = fn[g, 2] if g >= 0 else 1.0
    fn[f, 3] = np.inf
    return False


@njit(**_JIT)
def _add_vertex(ra, va, rb, vb, V, nv, dx, dy, dz):
    ax, ay, az = support_world(ra, va, dx, dy, dz)
    bx, by, bz = support_world(rb, vb, -dx, -dy, -dz)
    V[nv, 0] = ax - bx
    V[nv, 1] = ay - by
    V[nv, 2] = az - bz
    V[nv, 3] = ax
    V[nv, 4] = ay
    V[nv, 5] = az
    V[nv, 6] = bx
    V[nv, 7] = by
    V[nv, 8] = bz


@njit(**_JIT)
def _any_perpendicular(ex, ey, ez):
    """A unit vector perpendicular to ``e`` (``e`` non-zero)."""
    axx, ayy, azz = abs(ex), abs(ey), abs(ez)
    if axx <= ayy and axx <= azz:
        px, py, pz = 0.0, -ez, ey
    elif ayy <= azz:
        px, py, pz = -ez, 0.0, ex
    else:
        px, py, pz = -ey, ex, 0.0
    ln = math.sqrt(px * px + py * py + pz * pz)
    return px / ln, py / ln, pz / ln


@njit(**_JIT)
def epa(ra, va, rb, vb, tol, maxit, S, n, lam, floor, res):
    """Expanding Polytope Algorithm (van den Bergen 2001) on the cores, from the GJK simplex.

    The polytope is kept as triangles with neighbour links; each iteration takes the face
    nearest to the origin (for a convex polytope containing the origin, the nearest face plane
    gives the distance to the boundary), asks the Minkowski difference for its support point
    along that face's normal, and stops when the support value exceeds the face distance by
    ``<= tol`` [m] (then ``face distance <= depth <= support value``). Otherwise the faces that
    see the new point are removed by a flood fill from the nearest face (so the removed region
    is connected) and the horizon is re-triangulated to the new point.

    A flat, collinear or single-point Minkowski difference (coplanar polygons, identical point
    cores) has no interior: depth 0, the normal of its plane (or any perpendicular).

    Writes ``res``: 0 depth, 1-3 normal (direction to translate b), 4-6 witness on a's core,
    7-9 on b's core, 10 status, 11 iterations.
    """
    maxv = maxit + 8
    maxf = 2 * maxv + 8
    nst = 2 * maxf + 8
    # two allocations sliced into views (no reshape: that calls a runtime helper)
    VF = np.empty((maxv + maxf, 9))
    V = VF[:maxv]
    fn = VF[maxv:, 0:4]
    II = np.empty((maxf + nst, 10), dtype=np.int64)
    fv = II[:maxf, 0:3]
    fadj = II[:maxf, 3:6]
    fadje = II[:maxf, 6:9]
    alive = II[:maxf, 9]
    freelist = II[maxf:, 0]
    stack_f = II[maxf:, 1]
    stack_e = II[maxf:, 2]
    hz_f = II[maxf:, 3]
    hz_e = II[maxf:, 4]
    newf = II[maxf:, 5]
    for i in range(n):
        for c in range(9):
            V[i, c] = S[i, c]
    nv = n
    # size of the Minkowski difference (sum of the AABB half diagonals), for the flatness
    # thresholds
    ext = ra[SIZE] + rb[SIZE]
    eps = max(_FLAT_REL * ext, floor)

    # -- blow the simplex up to a tetrahedron ------------------------------------------------
    fnx, fny, fnz = 0.0, 0.0, 1.0  # normal reported if the difference turns out degenerate
    degenerate = False
    if nv == 1:
        found = False
        for dd in range(6):
            sgn = 1.0 if dd < 3 else -1.0
            a_ = dd % 3
            _add_vertex(ra, va, rb, vb, V, nv, sgn * (a_ == 0), sgn * (a_ == 1), sgn * (a_ == 2))
            ddx = V[nv, 0] - V[0, 0]
            ddy = V[nv, 1] - V[0, 1]
            ddz = V[nv, 2] - V[0, 2]
            if math.sqrt(ddx * ddx + ddy * ddy + ddz * ddz) > eps:
                found = True
                break
        if found:
            nv = 2
        else:
            degenerate = True
    if not degenerate and nv == 2:
        ex, ey, ez = V[1, 0] - V[0, 0], V[1, 1] - V[0, 1], V[1, 2] - V[0, 2]
        le = math.sqrt(ex * ex + ey * ey + ez * ez)
        p1x, p1y, p1z = _any_perpendicular(ex, ey, ez)
        # p2 = e x p1 / |e|
        p2x = (ey * p1z - ez * p1y) / le
        p2y = (ez * p1x - ex * p1z) / le
        p2z = (ex * p1y - ey * p1x) / le
        fnx, fny, fnz = p1x, p1y, p1z
        found = False
        for dd in range(6):
            ang = dd * (math.pi / 3.0)
            ca, sa = math.cos(ang), math.sin(ang)
            _add_vertex(
                ra, va, rb, vb, V, nv, ca * p1x + sa * p2x, ca * p1y + sa * p2y, ca * p1z + sa * p2z
            )
            qx, qy, qz = V[nv, 0] - V[0, 0], V[nv, 1] - V[0, 1], V[nv, 2] - V[0, 2]
            cx = (qy * ez - qz * ey) / le
            cy = (qz * ex - qx * ez) / le
            cz = (qx * ey - qy * ex) / le
            if math.sqrt(cx * cx + cy * cy + cz * cz) > eps:
                found = True
                break
        if found:
            nv = 3
        else:
            degenerate = True
    if not degenerate and nv == 3:
        ux, uy, uz = V[1, 0] - V[0, 0], V[1, 1] - V[0, 1], V[1, 2] - V[0, 2]
        wx, wy, wz = V[2, 0] - V[0, 0], V[2, 1] - V[0, 1], V[2, 2] - V[0, 2]
        nx = uy * wz - uz * wy
        ny = uz * wx - ux * wz
        nz = ux * wy - uy * wx
        ln = math.sqrt(nx * nx + ny * ny + nz * nz)
        nx /= ln
        ny /= ln
        nz /= ln
        fnx, fny, fnz = nx, ny, nz
        _add_vertex(ra, va, rb, vb, V, 3, nx, ny, nz)
        hp = nx * (V[3, 0] - V[0, 0]) + ny * (V[3, 1] - V[0, 1]) + nz * (V[3, 2] - V[0, 2])
        _add_vertex(ra, va, rb, vb, V, 4, -nx, -ny, -nz)
        hm = -(nx * (V[4, 0] - V[0, 0]) + ny * (V[4, 1] - V[0, 1]) + nz * (V[4, 2] - V[0, 2]))
        if max(hp, hm) <= eps:
            degenerate = True
        else:
            if hm > hp:
                for c in range(9):
                    V[3, c] = V[4, c]
            nv = 4
    if degenerate:
        # no interior: the origin is on the boundary of a flat difference -> depth 0
        res[0] = 0.0
        # orient the normal along b - a when that is defined (a conventional choice)
        sx = rb[T] - ra[T]
        sy = rb[T + 1] - ra[T + 1]
        sz = rb[T + 2] - ra[T + 2]
        if fnx * sx + fny * sy + fnz * sz < 0.0:
            fnx, fny, fnz = -fnx, -fny, -fnz
        res[1] = fnx
        res[2] = fny
        res[3] = fnz
        for c in range(3):
            wa = 0.0
            wb = 0.0
            for i in range(n):
                wa += lam[i] * S[i, 3 + c]
                wb += lam[i] * S[i, 6 + c]
            res[4 + c] = wa
            res[7 + c] = wb
        res[10] = ST_CONVERGED
        res[11] = 0
        return
    # -- initial tetrahedron, faces oriented outward ----------------------------------------
    vol = _det3(
        V[1, 0] - V[0, 0], V[1, 1] - V[0, 1], V[1, 2] - V[0, 2],
        V[2, 0] - V[0, 0], V[2, 1] - V[0, 1], V[2, 2] - V[0, 2],
        V[3, 0] - V[0, 0], V[3, 1] - V[0, 1], V[3, 2] - V[0, 2],
    )  # fmt: skip
    if vol > 0.0:
        for c in range(9):
            tmpv = V[1, c]
            V[1, c] = V[2, c]
            V[2, c] = tmpv
    fv[0, 0], fv[0, 1], fv[0, 2] = 0, 1, 2
    fv[1, 0], fv[1, 1], fv[1, 2] = 0, 3, 1
    fv[2, 0], fv[2, 1], fv[2, 2] = 0, 2, 3
    fv[3, 0], fv[3, 1], fv[3, 2] = 1, 3, 2
    nf = 4
    for f in range(4):
        alive[f] = True
    # neighbours across each edge (edge e runs from vertex e to vertex e+1 of the face)
    fadj[0, 0], fadj[0, 1], fadj[0, 2] = 1, 3, 2
    fadj[1, 0], fadj[1, 1], fadj[1, 2] = 2, 3, 0
    fadj[2, 0], fadj[2, 1], fadj[2, 2] = 0, 3, 1
    fadj[3, 0], fadj[3, 1], fadj[3, 2] = 1, 2, 0
    fadje[0, 0], fadje[0, 1], fadje[0, 2] = 2, 2, 0
    fadje[1, 0], fadje[1, 1], fadje[1, 2] = 2, 0, 0
    fadje[2, 0], fadje[2, 1], fadje[2, 2] = 2, 1, 0
    fadje[3, 0], fadje[3, 1], fadje[3, 2] = 1, 1, 1
    for f in range(4):
        _face_plane(V, fv, fn, f, -1)
    nfree = 0
    status = ST_MAX_ITER
    it = 0
    best = 0
    while True:
        # nearest face
        best = -1
        bd = np.inf
        for f in range(nf):
            if alive[f] and fn[f, 3] < bd:
                bd = fn[f, 3]
                best = f
        if best < 0:
            status = ST_DEGENERATE
            break
        if it >= maxit or nv >= maxv:
            status = ST_MAX_ITER
            break
        it += 1
        nx, ny, nz, d = fn[best, 0], fn[best, 1], fn[best, 2], fn[best, 3]
        ax, ay, az = _support_world_inl(ra, va, nx, ny, nz)
        bx, by, bz = _support_world_inl(rb, vb, -nx, -ny, -nz)
        V[nv, 0] = ax - bx
        V[nv, 1] = ay - by
        V[nv, 2] = az - bz
        V[nv, 3] = ax
        V[nv, 4] = ay
        V[nv, 5] = az
        V[nv, 6] = bx
        V[nv, 7] = by
        V[nv, 8] = bz
        wx, wy, wz = V[nv, 0], V[nv, 1], V[nv, 2]
        sv = nx * wx + ny * wy + nz * wz
        if sv - d <= tol:
            status = ST_CONVERGED
            break
        # a support point equal to a vertex of the face brings nothing new
        dup = False
        for q in range(3):
            k = fv[best, q]
            if V[k, 0] == wx and V[k, 1] == wy and V[k, 2] == wz:
                dup = True
        if dup:
            status = ST_CONVERGED if sv - d <= eps else ST_DEGENERATE
            break
        # flood fill the faces that see w, collecting the horizon (ordered, as a DFS)
        alive[best] = False
        freelist[nfree] = best
        nfree += 1
        sp = 0
        for q in range(2, -1, -1):
            stack_f[sp] = best
            stack_e[sp] = q
            sp += 1
        nh = 0
        while sp > 0:
            sp -= 1
            f = stack_f[sp]
            e = stack_e[sp]
            g = fadj[f, e]
            if not alive[g]:
                continue
            eg = fadje[f, e]
            if fn[g, 0] * wx + fn[g, 1] * wy + fn[g, 2] * wz - fn[g, 3] > eps or (
                fn[g, 3] == np.inf
            ):
                alive[g] = False
                freelist[nfree] = g
                nfree += 1
                stack_f[sp] = g
                stack_e[sp] = (eg + 2) % 3
                sp += 1
                stack_f[sp] = g
                stack_e[sp] = (eg + 1) % 3
                sp += 1
            else:
                hz_f[nh] = g
                hz_e[nh] = eg
                nh += 1
        ok = nh >= 3
        # a horizon vertex may start only one horizon edge (a simple loop)
        if ok:
            for h in range(nh):
                s0 = fv[hz_f[h], (hz_e[h] + 1) % 3]
                for h2 in range(h + 1, nh):
                    if fv[hz_f[h2], (hz_e[h2] + 1) % 3] == s0:
                        ok = False
        if not ok or nh > nfree + (maxf - nf):
            # topology broken by round-off: keep the best face found so far
            alive[best] = True
            status = ST_DEGENERATE
            break
        # new faces (b, a, w) on each horizon edge a->b of face g
        for h in range(nh):
            if nfree > 0:
                nfree -= 1
                f = freelist[nfree]
            else:
                f = nf
                nf += 1
            newf[h] = f
            g = hz_f[h]
            eg = hz_e[h]
            a_ = fv[g, eg]
            b_ = fv[g, (eg + 1) % 3]
            fv[f, 0] = b_
            fv[f, 1] = a_
            fv[f, 2] = nv
            fadj[f, 0] = g
            fadje[f, 0] = eg
            fadj[g, eg] = f
            fadje[g, eg] = 0
            alive[f] = True
        # link the new faces to each other: edge 1 (a->w) of one with edge 2 (w->b) of another
        for h in range(nh):
            f = newf[h]
            a_ = fv[f, 1]
            for h2 in range(nh):
                f2 = newf[h2]
                if fv[f2, 0] == a_:
                    fadj[f, 1] = f2
                    fadje[f, 1] = 2
                    fadj[f2, 2] = f
                    fadje[f2, 2] = 1
        for h in range(nh):
            _face_plane(V, fv, fn, newf[h], hz_f[h])
        nv += 1
    # -- result from the nearest face ----------------------------------------------------------
    f = best
    nx, ny, nz, d = fn[f, 0], fn[f, 1], fn[f, 2], fn[f, 3]
    if not d > 0.0:
        d = 0.0
    # barycentric weights of the projection d*n on the face, by the signed-areas routine on
    # the translated triangle (robust when the projection falls on an edge)
    px, py, pz = d * nx, d * ny, d * nz
    # Coplanar faces tie for the nearest plane (a box face is two triangles) and the projection
    # of the origin may lie in the neighbour: take the near-tied face that contains it. Near
    # means within the tolerance the depth is known to: the offsets of coplanar faces differ by
    # their round-off, 1e-12 m for slivers of a cylinder's cap, and the face that won by that
    # (a polygon through a cylinder's centre) held the projection 5 cm outside it.
    tie = max(eps, tol)
    bestd2 = np.inf
    l0 = l1 = l2 = 0.0
    i0 = i1 = i2 = 0
    for g in range(nf):
        if not alive[g] or (
            g != f
            and (fn[g, 3] - d > tie or fn[g, 0] * nx + fn[g, 1] * ny + fn[g, 2] * nz < 1.0 - 1e-9)
        ):
            continue
        j0, j1, j2 = fv[g, 0], fv[g, 1], fv[g, 2]
        _, m0, m1, m2 = _s2d(
            V[j0, 0] - px, V[j0, 1] - py, V[j0, 2] - pz,
            V[j1, 0] - px, V[j1, 1] - py, V[j1, 2] - pz,
            V[j2, 0] - px, V[j2, 1] - py, V[j2, 2] - pz,
        )  # fmt: skip
        qx = m0 * V[j0, 0] + m1 * V[j1, 0] + m2 * V[j2, 0] - px
        qy = m0 * V[j0, 1] + m1 * V[j1, 1] + m2 * V[j2, 1] - py
        qz = m0 * V[j0, 2] + m1 * V[j1, 2] + m2 * V[j2, 2] - pz
        q2 = qx * qx + qy * qy + qz * qz
        if q2 < bestd2:
            bestd2 = q2
            l0, l1, l2, i0, i1, i2 = m0, m1, m2, j0, j1, j2
    for c in range(3):
        wa = l0 * V[i0, 3 + c] + l1 * V[i1, 3 + c] + l2 * V[i2, 3 + c]
        wb = l0 * V[i0, 6 + c] + l1 * V[i1, 6 + c] + l2 * V[i2, 6 + c]
        res[4 + c] = wa
        res[7 + c] = wb
    res[0] = d
    res[1] = nx
    res[2] = ny
    res[3] = nz
    res[10] = status
    res[11] = it


# ---- closed forms ------------------------------------------------------------------------------


@njit(**_JIT)
def _length_unit3(x, y, z):
    """``|(x, y, z)|`` and the unit vector along it (0 and (0, 0, 0) for the zero vector),
    without underflow: below ~1e-150 the squares are subnormal or 0, and a direction divided by
    their root is not a unit vector (two spheres 1e-160 m apart gave a normal 1.0000056 long).
    There the direction comes from the vector scaled by its largest component (the length, if
    subnormal, is as coarse as subnormals are; the direction is not)."""
    s = max(abs(x), abs(y), abs(z))
    if s == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    if s > 1e-150:
        d = math.sqrt(x * x + y * y + z * z)
        return d, x / d, y / d, z / d
    x, y, z = x / s, y / s, z / s
    k = math.sqrt(x * x + y * y + z * z)
    return s * k, x / k, y / k, z / k


@njit(**_JIT)
def _sphere_sphere(ra, rb, pen, out):
    cax, cay, caz = ra[T], ra[T + 1], ra[T + 2]
    dx, dy, dz = rb[T] - cax, rb[T + 1] - cay, rb[T + 2] - caz
    dist, nx, ny, nz = _length_unit3(dx, dy, dz)
    r_a = ra[RAD]
    r_b = rb[RAD]
    out[O_ITER] = 0
    out[O_GJK_IT] = 0
    out[O_EPA_IT] = 0
    out[O_STATUS] = ST_CONVERGED
    if not dist > 0.0:
        nx, ny, nz = 0.0, 0.0, 1.0
    _finish_round(
        cax, cay, caz, rb[T], rb[T + 1], rb[T + 2], dist, nx, ny, nz, r_a, r_b, pen, dx, dy, dz, out
    )


@njit(**_JIT)
def _finish_round(
    pax, pay, paz, pbx, pby, pbz, dcore, nx, ny, nz, r_a, r_b, pen, sx, sy, sz, out
):  # fmt: skip
    """Result from core witnesses ``pa``, ``pb`` at core distance ``dcore > 0`` along ``n``
    (a->b) and radii: separated, or overlapping through the radii only (exact depth)."""
    r = r_a + r_b
    if dcore > r:
        out[O_DIST] = dcore - r
        out[O_DEPTH] = 0.0
        out[O_COLL] = 0.0
        out[O_WA] = pax + r_a * nx
        out[O_WA + 1] = pay + r_a * ny
        out[O_WA + 2] = paz + r_a * nz
        out[O_WB] = pbx - r_b * nx
        out[O_WB + 1] = pby - r_b * ny
        out[O_WB + 2] = pbz - r_b * nz
        out[O_N] = nx
        out[O_N + 1] = ny
        out[O_N + 2] = nz
        return
    out[O_DIST] = 0.0
    out[O_COLL] = 1.0
    if pen:
        out[O_DEPTH] = r - dcore
        out[O_WA] = pax + r_a * nx
        out[O_WA + 1] = pay + r_a * ny
        out[O_WA + 2] = paz + r_a * nz
        out[O_WB] = pbx - r_b * nx
        out[O_WB + 1] = pby - r_b * ny
        out[O_WB + 2] = pbz - r_b * nz
        out[O_N] = nx
        out[O_N + 1] = ny
        out[O_N + 2] = nz
    else:
        out[O_DEPTH] = 0.0
        s = r_a / r if r > 0.0 else 0.5
        out[O_WA] = out[O_WB] = pax + s * (pbx - pax)
        out[O_WA + 1] = out[O_WB + 1] = pay + s * (pby - pay)
        out[O_WA + 2] = out[O_WB + 2] = paz + s * (pbz - paz)
        _conventional_normal(sx, sy, sz, out)


@njit(**_JIT)
def _conventional_normal(sx, sy, sz, out):
    """Normal reported when overlapping with ``penetration=False``: ``s`` = b's position minus
    a's, normalised (+z when they coincide)."""
    s, nx, ny, nz = _length_unit3(sx, sy, sz)
    if s > 0.0:
        out[O_N] = nx
        out[O_N + 1] = ny
        out[O_N + 2] = nz
    else:
        out[O_N] = 0.0
        out[O_N + 1] = 0.0
        out[O_N + 2] = 1.0


@njit(**_JIT)
def _sphere_box(rs, rbox, pen, flip, out):
    """Closed form for a point core (sphere) against a box under a similarity map.
    ``flip``: the sphere is body b (results are written for the pair order a=box, b=sphere)."""
    s = rbox[SCALE]
    s2 = s * s
    cx, cy, cz = rs[T] - rbox[T], rs[T + 1] - rbox[T + 1], rs[T + 2] - rbox[T + 2]
    sbx, sby, sbz = cx, cy, cz  # sphere minus box position
    # local coordinates: M^{-1} = M^T / s²
    lx = (rbox[M] * cx + rbox[M + 3] * cy + rbox[M + 6] * cz) / s2
    ly = (rbox[M + 1] * cx + rbox[M + 4] * cy + rbox[M + 7] * cz) / s2
    lz = (rbox[M + 2] * cx + rbox[M + 5] * cy + rbox[M + 8] * cz) / s2
    hx, hy, hz = rbox[P0], rbox[P1], rbox[P2]
    qx = min(max(lx, -hx), hx)
    qy = min(max(ly, -hy), hy)
    qz = min(max(lz, -hz), hz)
    wqx = rbox[M] * qx + rbox[M + 1] * qy + rbox[M + 2] * qz + rbox[T]
    wqy = rbox[M + 3] * qx + rbox[M + 4] * qy + rbox[M + 5] * qz + rbox[T + 1]
    wqz = rbox[M + 6] * qx + rbox[M + 7] * qy + rbox[M + 8] * qz + rbox[T + 2]
    out[O_ITER] = 0
    out[O_GJK_IT] = 0
    out[O_EPA_IT] = 0
    out[O_STATUS] = ST_CONVERGED
    r_s = rs[RAD]
    r_box = rbox[RAD]
    inside = qx == lx and qy == ly and qz == lz
    if not inside:
        # box core point wq, sphere centre c: core distance and direction box -> sphere, from
        # the local offset l - q (exactly 0 along the axes not clamped), not from c - wq: for a
        # centre a nanometre off a face, c - wq is all rounding error across the face, and a
        # direction tilted by it meets the face's far corners (support off by size x tilt)
        dx, dy, dz = lx - qx, ly - qy, lz - qz
        ex = rbox[M] * dx + rbox[M + 1] * dy + rbox[M + 2] * dz
        ey = rbox[M + 3] * dx + rbox[M + 4] * dy + rbox[M + 5] * dz
        ez = rbox[M + 6] * dx + rbox[M + 7] * dy + rbox[M + 8] * dz
        dc, nx, ny, nz = _length_unit3(ex, ey, ez)
        if dc > 0.0:
            if flip:  # a = box, b = sphere: n from a to b is box -> sphere
                _finish_round(
                    wqx, wqy, wqz, rs[T], rs[T + 1], rs[T + 2], dc, nx, ny, nz, r_box, r_s,
                    pen, sbx, sby, sbz, out,
                )  # fmt: skip
            else:
                _finish_round(
                    rs[T], rs[T + 1], rs[T + 2], wqx, wqy, wqz, dc, -nx, -ny, -nz, r_s, r_box,
                    pen, -sbx, -sby, -sbz, out,
                )  # fmt: skip
            return True
    # centre inside the box core: leave through the nearest face (local units, scaled by s)
    best = np.inf
    axis = 0
    sg = 1.0
    for i in range(3):
        li = lx if i == 0 else (ly if i == 1 else lz)
        hi = hx if i == 0 else (hy if i == 1 else hz)
        dpos = hi - li
        dneg = li + hi
        if dpos < best:
            best, axis, sg = dpos, i, 1.0
        if dneg < best:
            best, axis, sg = dneg, i, -1.0
    # world outward face normal m of the box
    mx, my, mz = rbox[M + axis] * sg, rbox[M + 3 + axis] * sg, rbox[M + 6 + axis] * sg
    lm = math.sqrt(mx * mx + my * my + mz * mz)
    mx, my, mz = mx / lm, my / lm, mz / lm
    depth_core = best * s
    out[O_DIST] = 0.0
    out[O_COLL] = 1.0
    if not pen:
        out[O_DEPTH] = 0.0
        for c in range(3):
            out[O_WA + c] = rs[T + c]
            out[O_WB + c] = rs[T + c]
        if flip:
            _conventional_normal(sbx, sby, sbz, out)
        else:
            _conventional_normal(-sbx, -sby, -sbz, out)
        return True
    depth = depth_core + r_s + r_box
    # the box's face point beyond the centre along m, and the sphere's point opposite to m
    fx, fy, fz = rs[T] + depth_core * mx, rs[T + 1] + depth_core * my, rs[T + 2] + depth_core * mz
    if flip:
        # a = box, b = sphere: translate the sphere (b) along +m
        out[O_N], out[O_N + 1], out[O_N + 2] = mx, my, mz
        out[O_WA] = fx + r_box * mx
        out[O_WA + 1] = fy + r_box * my
        out[O_WA + 2] = fz + r_box * mz
        out[O_WB] = rs[T] - r_s * mx
        out[O_WB + 1] = rs[T + 1] - r_s * my
        out[O_WB + 2] = rs[T + 2] - r_s * mz
    else:
        # a = sphere, b = box: translate the box (b) along -m
        out[O_N], out[O_N + 1], out[O_N + 2] = -mx, -my, -mz
        out[O_WA] = rs[T] - r_s * mx
        out[O_WA + 1] = rs[T + 1] - r_s * my
        out[O_WA + 2] = rs[T + 2] - r_s * mz
        out[O_WB] = fx + r_box * mx
        out[O_WB + 1] = fy + r_box * my
        out[O_WB + 2] = fz + r_box * mz
    out[O_DEPTH] = depth
    return True


# ---- one pair ------------------------------------------------------------------------------


WS = (8, 12)


@njit(**_JIT)
def pair_into(ra, va, rb, vb, tol, maxit, flags, out, ws):
    """Distance / penetration of one pair of packed bodies into ``out`` (layout ``O_*``)."""
    pen = (flags & F_PENETRATION) != 0
    ka = int(ra[KIND])
    kb = int(rb[KIND])
    if (flags & F_NO_FAST_PATHS) == 0:
        if ka == K_POINT and kb == K_POINT:
            _sphere_sphere(ra, rb, pen, out)
            return
        if ka == K_POINT and kb == K_BOX and rb[SCALE] > 0.0:
            _sphere_box(ra, rb, pen, False, out)
            return
        if kb == K_POINT and ka == K_BOX and ra[SCALE] > 0.0:
            _sphere_box(rb, ra, pen, True, out)
            return
    # ws: (8, 12) scratch; rows 0-3 hold the simplex (columns 0-8), row 4 its weights, row 5
    # GJK's results, row 6 EPA's. Row views of a C array need no reshape helper call.
    S = ws
    lam = ws[4]
    res = ws[5]
    epares = ws[6]
    n = gjk(ra, va, rb, vb, tol, maxit, S, lam, res)
    dcore = res[0]
    status = int(res[1])
    git = int(res[2])
    inside = res[3] != 0.0
    floor = res[4]
    out[O_GJK_IT] = git
    out[O_EPA_IT] = 0
    out[O_ITER] = git
    out[O_STATUS] = status
    r_a = ra[RAD]
    r_b = rb[RAD]
    if not inside:
        _witnesses(S, lam, n, out)
        pax, pay, paz = out[O_WA], out[O_WA + 1], out[O_WA + 2]
        pbx, pby, pbz = out[O_WB], out[O_WB + 1], out[O_WB + 2]
        # normal from the simplex point v = pa - pb (more accurate than pb - pa recomputed)
        vx = lam[0] * S[0, 0] + lam[1] * S[1, 0] + lam[2] * S[2, 0] + lam[3] * S[3, 0]
        vy = lam[0] * S[0, 1] + lam[1] * S[1, 1] + lam[2] * S[2, 1] + lam[3] * S[3, 1]
        vz = lam[0] * S[0, 2] + lam[1] * S[1, 2] + lam[2] * S[2, 2] + lam[3] * S[3, 2]
        lv = math.sqrt(vx * vx + vy * vy + vz * vz)
        nx, ny, nz = -vx / lv, -vy / lv, -vz / lv
        reported = pen or dcore > r_a + r_b  # else the normal is the conventional one
        if n >= 2 and reported and dcore <= _TOUCH_REL * (ra[SIZE] + rb[SIZE]):
            # Cores all but touching (a capsule resting on a box, two discs 1e-13 m apart):
            # v, interpolated between simplex vertices of size ~1, has a round-off of ~1e-16
            # m, so its direction is ~1e-16 / |v| rad off, and it is the reported normal. EPA
            # on the cores gives it from the geometry (a face's normal; for a flat difference,
            # its plane's). Distance or depth stay |v| - r or r - |v|. (A one-vertex simplex,
            # e.g. two point cores, has v as the plain difference of two support points.)
            epa(ra, va, rb, vb, tol, maxit, S, n, lam, floor, epares)
            eit = int(epares[11])
            out[O_EPA_IT] = eit
            out[O_ITER] = git + eit
            if int(epares[10]) == ST_CONVERGED:
                ex, ey, ez = epares[1], epares[2], epares[3]
                sign = 1.0 if ex * nx + ey * ny + ez * nz >= 0.0 else -1.0  # v's side
                nx, ny, nz = sign * ex, sign * ey, sign * ez
        _finish_round(
            pax, pay, paz, pbx, pby, pbz, dcore, nx, ny, nz, r_a, r_b, pen,
            rb[T] - ra[T], rb[T + 1] - ra[T + 1], rb[T + 2] - ra[T + 2], out,
        )  # fmt: skip
        return
    # cores intersect (or touch)
    out[O_DIST] = 0.0
    out[O_COLL] = 1.0
    if not pen:
        _witnesses(S, lam, n, out)
        for c in range(3):
            x = 0.5 * (out[O_WA + c] + out[O_WB + c])
            out[O_WA + c] = x
            out[O_WB + c] = x
        out[O_DEPTH] = 0.0
        _conventional_normal(rb[T] - ra[T], rb[T + 1] - ra[T + 1], rb[T + 2] - ra[T + 2], out)
        return
    epa(ra, va, rb, vb, tol, maxit, S, n, lam, floor, epares)
    nx, ny, nz = epares[1], epares[2], epares[3]
    out[O_DEPTH] = epares[0] + r_a + r_b
    out[O_N] = nx
    out[O_N + 1] = ny
    out[O_N + 2] = nz
    for c in range(3):
        nc = epares[1 + c]
        out[O_WA + c] = epares[4 + c] + r_a * nc
        out[O_WB + c] = epares[7 + c] - r_b * nc
    eit = int(epares[11])
    out[O_EPA_IT] = eit
    out[O_ITER] = git + eit
    est = int(epares[10])
    if est != ST_CONVERGED:
        out[O_STATUS] = est


@njit(**_JIT)
def _flat_result(out):
    """A pair's ``out`` row as the flat tuple the Python side unpacks (see ``pair``)."""
    return (
        out[O_DIST],
        out[O_DEPTH],
        int(out[O_ITER]),
        int(out[O_STATUS]),
        out[O_COLL] != 0.0,
        out[O_WA],
        out[O_WA + 1],
        out[O_WA + 2],
        out[O_WB],
        out[O_WB + 1],
        out[O_WB + 2],
        out[O_N],
        out[O_N + 1],
        out[O_N + 2],
    )


@njit(**_JIT)
def pair_nv(ra, rb, tol, maxit, flags):
    """``pair`` for two bodies without vertex arrays (fewer arguments to unbox from Python)."""
    # zeroed, not np.empty: a path that reads a simplex slot it did not fill must see 0, not
    # whatever the allocator left there (intermittent NaN witnesses were seen over HTTP)
    ws = np.zeros(WS)
    out = np.zeros(OUT)
    nov = np.empty((0, 3))
    pair_into(_tup(ra), nov, _tup(rb), nov, tol, maxit, flags, out, ws)
    return _flat_result(out)


@njit(**_JIT)
def pair(ra, va, rb, vb, tol, maxit, flags):
    """Entry point for one pair from Python. Returns ``(distance, depth, iterations, status,
    colliding, witness_a (3), witness_b (3), normal (3))`` as one flat tuple: boxing numbers
    is cheaper than allocating and returning an array."""
    ws = np.zeros(WS)
    out = np.zeros(OUT)
    pair_into(_tup(ra), va, _tup(rb), vb, tol, maxit, flags, out, ws)
    return _flat_result(out)


# ---- scene ---------------------------------------------------------------------------------


@njit(**_JIT)
def _aabb_gap(ra, rows, i):
    g2 = 0.0
    for c in range(3):
        g = max(rows[i, LO + c] - ra[HI + c], ra[LO + c] - rows[i, HI + c], 0.0)
        g2 += g * g
    return math.sqrt(g2)


@njit(**_JIT)
def _sift_down(keys, ids, start, n):
    i = start
    while True:
        left = 2 * i + 1
        if left >= n:
            return
        c = left
        if left + 1 < n and keys[left + 1] < keys[left]:
            c = left + 1
        if keys[c] < keys[i]:
            keys[i], keys[c] = keys[c], keys[i]
            ids[i], ids[c] = ids[c], ids[i]
            i = c
        else:
            return


@njit(**_JIT)
def scene(ra, va, rows, verts, tol, maxit, flags, max_distance, out, done):
    """One body against many: ``out[i]`` for the obstacles evaluated (``done[i] = 1``).

    ``max_distance < 0``: evaluate every obstacle. Otherwise evaluate exactly the obstacles
    whose AABB gap (a lower bound of the distance) is ``<= max_distance``, then, if none of
    them is within ``max_distance``, the rest in increasing order of that lower bound (a binary
    heap) until the lower bound exceeds the best distance found: branch and bound, so that
    ``min_distance`` is exact over all obstacles while most of them cost one AABB test.

    Returns ``(nearest, min_distance, evaluated)``; ``nearest = -1`` when there are none.
    Among colliding obstacles the nearest is the deepest.
    """
    n = rows.shape[0]
    ws = np.zeros(WS)
    rt = _tup(ra)
    nevaluated = 0
    best = np.inf
    if max_distance < 0.0:
        for i in range(n):
            pair_into(rt, va, _tup(rows[i]), verts, tol, maxit, flags, out[i], ws)
            done[i] = 1
        nevaluated = n
    else:
        keys = np.empty(n)
        ids = np.empty(n, dtype=np.int64)
        nrest = 0
        for i in range(n):
            lb = _aabb_gap(ra, rows, i)
            if lb <= max_distance:
                pair_into(rt, va, _tup(rows[i]), verts, tol, maxit, flags, out[i], ws)
                done[i] = 1
                nevaluated += 1
                if out[i, O_DIST] < best:
                    best = out[i, O_DIST]
            else:
                done[i] = 0
                keys[nrest] = lb
                ids[nrest] = i
                nrest += 1
        if not best <= max_distance and nrest > 0:
            for s in range(nrest // 2 - 1, -1, -1):
                _sift_down(keys, ids, s, nrest)
            m = nrest
            while m > 0 and keys[0] <= best:
                i = ids[0]
                pair_into(rt, va, _tup(rows[i]), verts, tol, maxit, flags, out[i], ws)
                done[i] = 2  # evaluated for the bound only (distance > max_distance)
                nevaluated += 1
                if out[i, O_DIST] < best:
                    best = out[i, O_DIST]
                m -= 1
                keys[0] = keys[m]
                ids[0] = ids[m]
                _sift_down(keys, ids, 0, m)
    nearest = -1
    best_key = np.inf
    for i in range(n):
        if done[i] != 0:
            key = -out[i, O_DEPTH] if out[i, O_COLL] != 0.0 else out[i, O_DIST]
            if key < best_key or nearest < 0:
                best_key = key
                nearest = i
    min_distance = np.inf
    if nearest >= 0:
        min_distance = out[nearest, O_DIST]
    return nearest, min_distance, nevaluated
