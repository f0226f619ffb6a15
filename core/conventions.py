"""Units, frames, orientations and sizes: stated once, here.

Every other module says "see ``core.conventions``" instead of repeating this table.

==================  ==========================================================================
topic               convention
==================  ==========================================================================
units               SI: m, s, m/s, m/s², rad. A non-SI quantity carries a suffix (``_deg``,
                    ``_ms``, ``_us``).
frame               right-handed, +z up (Rerun's ``RIGHT_HAND_Z_UP``).
crane axes          x = travel along the aisle, z = lift (vertical), y = fork (into the rack).
                    The seed paper's "X horizontal, Y vertical" rack face is our x and z.
quaternions         scalar-last ``(x, y, z, w)``, named ``quat_xyzw`` wherever they appear;
                    normalised on input; a zero or non-finite quaternion is invalid.
poses               ``world_from_local``: ``p_world = R @ (L @ p_local) + t`` where ``L`` is the
                    optional 3x3 ``linear`` map applied in the local frame, ``R`` the rotation of
                    ``quat_xyzw`` and ``t`` the position.
shape sizes         half sizes and radii only: ``half_extents``, ``half_length``, ``radius``;
                    never a full ``size`` or ``height``.
shape axis          centred at the local origin, symmetry axis along local +z; cone base at
                    z = -half_length, apex at z = +half_length; capsule ``half_length`` is half
                    its inner segment (the caps add ``radius`` beyond it).
planar shapes       ``polygon`` and ``circle`` lie in the local z = 0 plane.
distances           unsigned, >= 0; 0 means touching or overlapping; penetration depth is its
                    own quantity; ``normal`` is a unit vector pointing from body a to body b.
tolerances          absolute and in metres unless the name ends in ``_rel``.
time                seconds from the start of the motion (``t = 0`` at ``current_position``).
==================  ==========================================================================
"""

from __future__ import annotations

from typing import Final

#: Largest magnitude accepted for a length or a coordinate [m] (SPEC §10).
MAX_LENGTH: Final = 1.0e6
#: Largest speed accepted [m/s] (or rad/s for a rotary axis).
MAX_SPEED: Final = 1.0e3
#: Largest acceleration accepted [m/s²] (or rad/s²).
MAX_ACCELERATION: Final = 1.0e4
#: Largest jerk accepted [m/s³] (or rad/s³).
MAX_JERK: Final = 1.0e6
#: Largest duration or handling time accepted [s].
MAX_DURATION: Final = 1.0e6
#: Largest number of periods of an n-period trajectory.
MAX_PERIODS: Final = 1.0e6
#: Most axes in one plan.
MAX_AXES: Final = 16
#: Most vertices in one convex hull or polygon.
MAX_VERTICES: Final = 10_000
#: Most obstacles in one scene query or simulation.
MAX_OBSTACLES: Final = 10_000
#: Most sample-axis values in one plan response.
MAX_SAMPLE_VALUES: Final = 1_000_000

SECONDS_PER_HOUR: Final = 3600.0
#: Largest cycle time [s] or throughput [1/h] reported; beyond it the limits are not a crane's.
MAX_CYCLE_FIGURE: Final = 1.0e12
