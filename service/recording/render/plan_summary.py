"""The /plan Summary: what was planned, in tables short enough for its panel.

The layout gives the Summary about half the right column of a 1600 × 900 viewer: it holds a
dozen table rows and a few axes without scrolling. So the per-axis table has one row per axis
and only what an operator compares across axes; the phases are in their own view (the lanes),
the waypoints in a table of their own, a crane move's clearance and a sweep's first contact in
the first table (part names or obstacle indices, first contact in bold), and the family
(``compare_n``) in a wide table after them. The title is a level 4 heading and the sections
bold lines: the viewer's level 1 heading takes three lines of the panel. What the marks mean is
said by the views' names and legends, and the README, not here.
"""

from __future__ import annotations

from collections.abc import Sequence

from schemas.plan import PlanResponse
from service.recording.render import plan_sweep
from service.recording.render.documents import g, log_summary
from service.recording.render.writer import Recording

#: Rows of a table before it is cut (the rest is in the Response).
MAX_ROWS = 16


def _n(value: float | None) -> str:
    return "—" if value is None else g(value, 4)


def _cut(rows: list[str], what: str) -> str:
    text = "".join(rows[:MAX_ROWS])
    if len(rows) > MAX_ROWS:
        text += f"\n… and {len(rows) - MAX_ROWS} more {what} (see the Response)\n"
    return text


def log_plan_summary(
    rec: Recording,
    plan: PlanResponse,
    labels: Sequence[str],
    bound: list[set[str]],
    marked: tuple[int, int],
) -> None:
    """``/summary`` of a /plan; ``marked`` is (samples marked on the curves, samples)."""
    profile = plan.profile
    title = "n-period trajectory" if profile == "n-period" else f"{profile} trajectory"
    sync = plan.synchronization
    if plan.synchronization_fallback:
        sync += " (fallback to time, see below)"
    shown, samples = marked
    rows = [
        ("profile, mode", f"{profile}, {plan.mode}"),
        ("synchronization", sync),
        ("duration [s] (last arrival)", g(plan.duration)),
        ("samples", str(samples) + ("" if shown == samples else f" ({shown} marked)")),
    ]  # fmt: skip
    if plan.clearance is not None:  # a crane move's result that must not be below the fold
        rows += _clearance(plan)
    if plan.sweep is not None:  # the same for a sweep
        rows += plan_sweep.summary_rows(plan)
    m = len(plan.axis_durations)
    head = "| axis | from → to [m] | arrival [s] | peak v, a | n | binds |"
    sep = "|---|---|---|---|---|---|"
    overshoot = plan.overshoot is not None and any(plan.overshoot)
    if overshoot:
        head, sep = head + " overshoot: range [m] |", sep + "---|"
    table = [head + "\n", sep + "\n"]
    for i in range(m):
        binds = ", ".join(sorted(bound[i])) or "—"
        row = (
            f"| {labels[i]} | {g(plan.current_position[i], 5)} → {g(plan.target_position[i], 5)} "
            f"| {g(plan.axis_durations[i], 5)} "
            f"| {g(plan.peak_velocity[i], 4)}, {g(plan.peak_acceleration[i], 4)} "
            f"| {_n(plan.n[i])} | {binds} |"
        )
        if overshoot:
            lo, hi = plan.position_extrema[i]
            row += f" {'yes' if plan.overshoot[i] else 'no'}: {g(lo, 5)} … {g(hi, 5)} |"
        table.append(row + "\n")
    extra = "**Per axis** (m, m/s, m/s²)\n\n" + _cut(table, "axes")
    if plan.synchronization_fallback:
        extra += f"\n**synchronization_fallback**: {plan.synchronization_fallback}\n"
    if plan.waypoints:
        extra += "\n**Waypoints** (diamonds on the curves)\n\n| # | t [s] | position | velocity |\n"
        extra += "|---|---|---|---|\n" + _cut(
            [
                f"| {k} | {g(w.time, 5)} | {', '.join(g(x, 4) for x in w.position)} "
                f"| {', '.join(g(x, 4) for x in w.velocity)} |\n"
                for k, w in enumerate(plan.waypoints)
            ],
            "waypoints",
        )
    if plan.alternatives:
        extra += _family(plan)
    log_summary(rec, title, rows, extra, level=4)


def _clearance(plan: PlanResponse) -> list[tuple[str, str]]:
    """The clearance rows of the first table: first contact (bold), least distance, checks."""
    cl = plan.clearance
    assert cl is not None
    if cl.first_contact_time is None:
        contact = "none: the move is clear"
    else:
        contact = (
            f"**{cl.first_contact_part} × {cl.first_contact_structure} at "
            f"{g(cl.first_contact_time, 4)} s**"
        )
    return [
        ("clearance: first contact", contact),
        ("least distance [m], when", f"{g(cl.min_distance, 4)} at {g(cl.time_of_min, 4)} s"),
        ("between (part, structure)", f"{cl.part}, {cl.structure}"),
        ("checks, guaranteed clear", f"{cl.checks}, {cl.guaranteed_clear}"),
    ]


#: compare_n members per row of the family table (a wide table is shorter).
FAMILY_COLUMNS = 3


def _family(plan: PlanResponse) -> str:
    """The compare_n family, :data:`FAMILY_COLUMNS` members a row: n and duration, "(!)" when
    a given limit is exceeded."""
    cells = [
        f"| {g(a.n, 4)} | {g(a.duration, 5)}{'' if a.within_limits else ' (!)'} "
        for a in plan.alternatives or []
    ]
    k = FAMILY_COLUMNS
    rows = ["".join(cells[r : r + k]) + "| | " * (k - len(cells[r : r + k])) + "|\n"
            for r in range(0, len(cells), k)]  # fmt: skip
    head = "| n | duration [s] " * k + "|\n" + "|---|---" * k + "|\n"
    return "\n**compare_n family** ((!): beyond a limit)\n\n" + head + _cut(rows, "rows")
