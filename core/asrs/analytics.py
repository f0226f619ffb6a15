"""The planner's view of one aisle: cycles under a storage policy, percentiles, dwell, queue.

One call, :func:`cycle_analytics`, answers for a rack face and crane (``core.asrs.cycle_time``
for the travel model):

* expected single/dual cycles and throughput under the storage policy (``core.asrs.storage``),
  in all and per class: a class's single cycle goes to a location uniform in its zone, its
  dual cycle stores and retrieves in the zone;
* percentiles of the single cycle ``2R + 2 T_LU`` (``R``'s quantile in closed form) and of the
  dual cycle ``W + 4 T_LU`` (``core.asrs.dual_cycle``);
* the expected response time of a retrieval that arrives at an idle crane, by where the crane
  waits (Egbelu & Wu 1993, "A comparison of dwell point rules in an automated storage/retrieval
  system", IJPR 31(11)): ``io``, the I/O point: one single cycle; ``midpoint``, the middle of
  the face ``(L/2, H/2)``: travel from there to the location, the way back, two handlings;
  ``last``, where the last job ended: at its storage location after a storage (probability
  ``storage_share``), at the I/O point after a retrieval;
* the queue at an arrival rate (``core.asrs.queueing``).

Units: see ``core.conventions``; throughputs and rates per hour.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from core import conventions as cv
from core.asrs.cycle_time import CycleTimes
from core.asrs.distributions import Face
from core.asrs.dual_cycle import DualCycle
from core.asrs.queueing import (
    CycleDistribution,
    QueueFigures,
    interleaved_queue,
    single_command_queue,
)
from core.asrs.storage import (
    ClassBasedStorage,
    Demand,
    RandomStorage,
    StoragePolicy,
    TurnoverStorage,
    Zone,
    gauss_on,
)
from core.errors import InvalidInput

DWELL_POINTS = ("io", "midpoint", "last")
#: Panels (4 Gauss nodes each) over ``[0, 3 t_max]`` on which the dual cycle's CDF is sampled
#: for the interleaving queue (``W <= 3 t_max``: each leg is at most ``t_max``).
DUAL_PANELS = 12


@dataclass(frozen=True)
class ClassFigures:
    """One class's expected cycles [s] and cycles per hour, and its zone."""

    name: str
    single_command: float
    dual_command: float
    throughput_single: float
    throughput_dual: float
    zone: Zone


@dataclass(frozen=True)
class Dwell:
    """Where the idle crane waits (``location`` [m], None for ``last``) and the expected
    response [s] of a retrieval that arrives then."""

    dwell_point: str
    location: tuple[float, float] | None
    retrieval_response: float


@dataclass(frozen=True)
class CycleAnalytics:
    """Everything :func:`cycle_analytics` answers; times in seconds (module docstring)."""

    storage: str
    expected_one_way: float
    travel_between: float
    single_command: float
    dual_command: float
    single_percentiles: tuple[float, ...]
    dual_percentiles: tuple[float, ...]
    classes: tuple[ClassFigures, ...]
    dwell: Dwell
    queue: QueueFigures | None

    def applied_to(self, cycle: CycleTimes) -> CycleTimes:
        """``cycle`` with the expectations and throughputs of this storage policy.

        Random storage keeps ``cycle``'s own figures (the Bozer-White closed forms).
        """
        if self.storage == "random":
            return cycle
        return replace(
            cycle,
            expected_one_way=self.expected_one_way,
            travel_between=self.travel_between,
            single_command=self.single_command,
            dual_command=self.dual_command,
            throughput_single=cv.SECONDS_PER_HOUR / self.single_command,
            throughput_dual=cv.SECONDS_PER_HOUR / self.dual_command,
        )


def _check(percentiles, dwell_point, arrival_rate, storage_share) -> None:
    for i, p in enumerate(percentiles):
        if not (0.0 < p < 100.0):
            raise InvalidInput(
                f"percentiles[{i}] = {p} must be in (0, 100)", loc=("percentiles", i)
            )
    if dwell_point not in DWELL_POINTS:
        raise InvalidInput(
            f"dwell_point {dwell_point!r} must be one of {', '.join(DWELL_POINTS)}",
            loc=("dwell_point",),
        )
    if arrival_rate is not None and not (0.0 < arrival_rate <= cv.MAX_CYCLE_FIGURE):
        raise InvalidInput(
            f"arrival_rate = {arrival_rate} /h must be in (0, {cv.MAX_CYCLE_FIGURE:g}]",
            loc=("arrival_rate",),
        )
    if not (0.0 <= storage_share <= 1.0):
        raise InvalidInput(
            f"storage_share = {storage_share} must be in [0, 1]", loc=("storage_share",)
        )


def _single_distribution(demand: Demand, tlu: float) -> CycleDistribution:
    """``S = 2 T_LU + 2R``: ``P(2R > t) = 1 - F_req(t/2)`` on ``2 ×`` the demand's panels."""
    r, w = gauss_on(demand.knots())
    e1, e2 = demand.moment(1), demand.moment(2)
    return CycleDistribution(
        mean=2.0 * e1 + 2.0 * tlu,
        second_moment=4.0 * e2 + 8.0 * tlu * e1 + 4.0 * tlu * tlu,
        lower=2.0 * tlu,
        nodes=2.0 * r,
        weights=2.0 * w,
        survival=1.0 - demand.cdf(r),
    )


def _dual_distribution(dual: DualCycle, mean: float, tlu: float) -> CycleDistribution:
    """``S = 4 T_LU + W``. ``E[S²]`` from ``∫ 2t P(W > t) dt`` on the sampled CDF."""
    knots = np.linspace(0.0, 3.0 * dual.demand.face.t_max, DUAL_PANELS + 1)
    t, w = gauss_on(knots, np.polynomial.legendre.leggauss(4))
    survival = 1.0 - dual.cdf(t)
    travel2 = float(np.sum(w * 2.0 * t * survival))
    travel = mean - 4.0 * tlu
    return CycleDistribution(
        mean=mean,
        second_moment=travel2 + 8.0 * tlu * travel + 16.0 * tlu * tlu,
        lower=4.0 * tlu,
        nodes=t,
        weights=w,
        survival=survival,
    )


def cycle_analytics(
    face: Face,
    *,
    load_unload_time: float = 0.0,
    storage: StoragePolicy | None = None,
    percentiles: Sequence[float] = (),
    dwell_point: str = "io",
    arrival_rate: float | None = None,
    storage_share: float = 0.5,
    interleave: bool = False,
) -> CycleAnalytics:
    """Cycle figures of ``face`` under ``storage`` (random by default).

    Parameters
    ----------
    face : Face
        Rack face and crane axes (``core.asrs.distributions``).
    load_unload_time : float, [s]
        ``T_LU`` per pick or deposit.
    storage : RandomStorage, ClassBasedStorage or TurnoverStorage
    percentiles : sequence of float, in (0, 100)
        Levels of the single- and dual-cycle percentiles, returned in this order.
    dwell_point : {"io", "midpoint", "last"}
    arrival_rate : float, [1/h], optional
        With it, the queue (``core.asrs.queueing``); ``storage_share`` of the requests are
        storages, and ``interleave`` combines a waiting storage and retrieval in one cycle.

    Raises
    ------
    InvalidInput
        A percentile outside (0, 100), an unknown dwell point, a rate or share out of range.
    """
    _check(percentiles, dwell_point, arrival_rate, storage_share)
    policy = storage or RandomStorage()
    demand = Demand(face, policy)
    tlu = load_unload_time
    e1, tb = demand.one_way_mean(), demand.between_mean()
    sc, dc = 2.0 * e1 + 2.0 * tlu, 2.0 * e1 + tb + 4.0 * tlu
    levels = np.asarray(percentiles, dtype=float) / 100.0
    dual = DualCycle(demand)
    single_p = 2.0 * demand.quantile(levels) + 2.0 * tlu if len(levels) else ()
    dual_p = dual.quantile(levels) + 4.0 * tlu if len(levels) else ()
    classes = []
    for i, zone in enumerate(demand.zones):
        zsc = 2.0 * demand.zone_one_way_mean(i) + 2.0 * tlu
        zdc = zsc + demand.zone_between_mean(i) + 2.0 * tlu
        hour = cv.SECONDS_PER_HOUR
        classes.append(ClassFigures(zone.name, zsc, zdc, hour / zsc, hour / zdc, zone))
    queue = None
    if arrival_rate is not None:
        single = _single_distribution(demand, tlu)
        queue = (
            interleaved_queue(
                arrival_rate, storage_share, single, _dual_distribution(dual, dc, tlu)
            )
            if interleave
            else single_command_queue(arrival_rate, storage_share, single)
        )
    return CycleAnalytics(
        storage=_kind(policy),
        expected_one_way=e1,
        travel_between=tb,
        single_command=sc,
        dual_command=dc,
        single_percentiles=tuple(float(v) for v in single_p),
        dual_percentiles=tuple(float(v) for v in dual_p),
        classes=tuple(classes),
        dwell=_dwell(face, demand, dwell_point, storage_share, sc, e1, tb, tlu),
        queue=queue,
    )


def _kind(policy: StoragePolicy) -> str:
    if isinstance(policy, ClassBasedStorage):
        return "class"
    return "turnover" if isinstance(policy, TurnoverStorage) else "random"


def _dwell(face, demand, point, storage_share, sc, e1, tb, tlu) -> Dwell:
    if point == "io":
        return Dwell(point, (0.0, 0.0), sc)
    if point == "midpoint":
        middle = (0.5 * face.length, 0.5 * face.height)
        return Dwell(point, middle, demand.from_point_mean(middle) + e1 + 2.0 * tlu)
    from_storage = tb + e1 + 2.0 * tlu  # from the last storage's location to B, back
    return Dwell(point, None, (1.0 - storage_share) * sc + storage_share * from_storage)
