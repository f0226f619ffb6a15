"""AS/RS (stacker-crane) cycle-time models: see ``core.asrs.cycle_time``; the planner's
analytics (storage policies, percentiles, dwell point, queue): see ``core.asrs.analytics``."""

from core.asrs.analytics import CycleAnalytics, cycle_analytics
from core.asrs.cycle_time import (
    AxisTravel,
    CycleTimes,
    DualJob,
    JobTime,
    SingleJob,
    cycle_times,
    job_times,
)
from core.asrs.distributions import Face
from core.asrs.storage import (
    ClassBasedStorage,
    RandomStorage,
    StorageClass,
    StoragePolicy,
    TurnoverStorage,
)

__all__ = [
    "AxisTravel",
    "ClassBasedStorage",
    "CycleAnalytics",
    "CycleTimes",
    "DualJob",
    "Face",
    "JobTime",
    "RandomStorage",
    "SingleJob",
    "StorageClass",
    "StoragePolicy",
    "TurnoverStorage",
    "cycle_analytics",
    "cycle_times",
    "job_times",
]
