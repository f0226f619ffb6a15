"""Motion planning: the seed paper's n-period trapezoid (§4) for one or many axes.

``trapezoid`` holds the profile of one axis and its time-optimal timing; ``planner`` the
multi-axis modes, synchronization and sampling. Beyond rest to rest (SPEC §14):
``state_to_state`` plans from any state to any state, with one axis's profiles in
``second_order`` (acceleration-limited), their representation in ``profile`` and the
synchronizations in ``synchronize``. Units: see ``core.conventions``.
"""

from core.motion.planner import Alternative, TrajectoryPlan, plan_trapezoid, sample_times
from core.motion.state_to_state import StateToStatePlan, plan_state_to_state

__all__ = [
    "Alternative",
    "StateToStatePlan",
    "TrajectoryPlan",
    "plan_state_to_state",
    "plan_trapezoid",
    "sample_times",
]
