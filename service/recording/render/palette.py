"""The recordings' colours (RGB, 0-255), one place for every drawing."""

from __future__ import annotations

import numpy as np

A = (66, 133, 244)  # /distance body a, /simulate's moving body
B = (251, 140, 0)  # /distance body b, the nearest obstacle, pushed obstacles where they ended
OBSTACLE = (150, 150, 150)
PUSHABLE_START = (120, 170, 120)
WITNESSES = ((220, 30, 30), (30, 170, 60))  # on a, on b
SEGMENT = (230, 200, 0)  # the closest-point segment, /simulate's path
NORMAL = (200, 0, 200)  # penetration and contact normals
CONTACT = (220, 30, 30)
LIGHT = (230, 230, 230)  # labelled marks: I/O, ends of a path, start and goal
PATH = (170, 170, 170)
OTHER_SEGMENTS = (120, 120, 120)  # a scene: to the obstacles that are not the nearest
NOW = (255, 60, 60)  # what moves along t: the point in axis space, the /cycle-time crane
FEM = (230, 60, 150)
RACK_FACE = (70, 74, 86, 255)
RACK_EDGE = (150, 155, 170)  # the rack face's outline
RACK_GRID = (70, 74, 86)  # its bays and levels
RACK_LABEL = (160, 165, 180)  # their numbers
RACK = (110, 120, 140)  # the warehouse's uprights and beams
RACK_TRANSLUCENT = (110, 120, 140, 110)  # the same, letting the crane in the aisle show
CRANE = {"mast": (225, 205, 40), "carriage": (245, 130, 20), "fork": (225, 50, 90),
         "camera": (40, 220, 255)}  # fmt: skip
CRANE_OTHER = (200, 200, 200)

_AXES = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
)  # fmt: skip


def axis(i: int) -> tuple[int, int, int]:
    """The colour of axis (or job) ``i``: a 10-colour cycle."""
    return _AXES[i % len(_AXES)]


def ramp(j: int, count: int) -> tuple[int, int, int]:
    """Blue (first) to yellow (last): the compare_n family in the order asked."""
    f = j / max(count - 1, 1)
    return (int(40 + 215 * f), int(90 + 130 * f), int(230 - 200 * f))


def dim(color: tuple[int, int, int]) -> tuple[int, int, int, int]:
    """``color`` at 45 % opacity: a limit that does not bind."""
    return (*color[:3], 115)


def shade(i: int, j: int, count: int) -> tuple[int, int, int]:
    """Axis ``i``'s colour for member ``j`` of ``count`` (the compare_n family of several
    axes): from dark (first) to light (last), so that every (axis, n) has its own colour."""
    if count <= 1:
        return axis(i)
    f = j / (count - 1)
    base = np.asarray(axis(i), dtype=np.float64)
    dark, light = 0.55 * base, base + 0.6 * (255.0 - base)
    r, g, b = np.rint(dark + f * (light - dark)).astype(int)
    return (int(r), int(g), int(b))


#: Phase kinds (``core.motion.profile.PHASE_KINDS``) in the /plan phase lanes, and "arrived".
PHASES = {
    "accelerate": (67, 160, 71), "cruise": (120, 144, 156), "decelerate": (229, 57, 53),
    "jerk": (171, 71, 188), "brake": (255, 143, 0), "arrived": (55, 60, 70), "hold": (55, 60, 70),
}  # fmt: skip


def phase(kind: str) -> tuple[int, int, int]:
    return PHASES.get(kind, CRANE_OTHER)
