"""AS/RS (stacker-crane) cycle-time models: see ``core.asrs.cycle_time``."""

from core.asrs.cycle_time import (
    AxisTravel,
    CycleTimes,
    DualJob,
    JobTime,
    SingleJob,
    cycle_times,
    job_times,
)

__all__ = [
    "AxisTravel",
    "CycleTimes",
    "DualJob",
    "JobTime",
    "SingleJob",
    "cycle_times",
    "job_times",
]
