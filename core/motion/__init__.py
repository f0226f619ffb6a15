"""Motion planning: the seed paper's n-period trapezoid (§4) for one or many axes.

``trapezoid`` holds the profile of one axis and its time-optimal timing; ``planner`` the
multi-axis modes, synchronization and sampling. Units: see ``core.conventions``.
"""

from core.motion.planner import Alternative, TrajectoryPlan, plan_trapezoid, sample_times

__all__ = ["Alternative", "TrajectoryPlan", "plan_trapezoid", "sample_times"]
