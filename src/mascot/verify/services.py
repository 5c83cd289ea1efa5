"""Check 2: every confirmed service ``phi^s`` (Eq. (8)) against the server's trace.

For each summary.json round of kind ``service`` with a ``confirmed_at``: the server's
trace from the confirmation (the label where it is then, then every region entered,
Section IV-B (c)) must satisfy the service task, and the reported finish (summary.json's
``finished_at`` and the server's ``service_done`` event) must be the first time it did,
to within ``finish_slack`` (one log period plus the time rounding): earlier means a
finish was claimed that the trajectory does not support, later means it was missed.
A confirmed service neither finished nor violated by the end of the run is an open
obligation of Eq. (8): ``pending``, not a violation (so is one met within a period of the
end, whose finish the log cannot show yet).
"""

from __future__ import annotations

import logging
from typing import Any

from .context import RunContext
from .progress import distinct_times, task_progress
from .report import CheckResult, Violation, status_of

__all__ = ["check_services", "check_service"]

log = logging.getLogger(__name__)


def check_services(ctx: RunContext, agent: str) -> list[CheckResult]:
    """One :func:`check_service` per confirmed service round ``agent`` served: every round
    events.jsonl shows confirmed, and every one summary.json does
    (:meth:`~mascot.verify.context.RunContext.obligations`).

    Parameters
    ----------
    ctx
        The run files being judged, read, with their tolerances.
    agent
        The serving agent's id.
    """
    return [check_service(ctx, q) for q in ctx.obligations("service") if q.get("to") == agent]


def check_service(ctx: RunContext, q: dict[str, Any]) -> CheckResult:
    """Judge one confirmed service round ``q`` (an entry of summary.json's ``requests``).

    Parameters
    ----------
    ctx
        The run files being judged, read, with their tolerances.
    q
        The request entry of summary.json (or of
        :meth:`~mascot.verify.context.RunContext.obligations`).

    Returns
    -------
    CheckResult
        ``service <round>`` of the server: ``pass`` when the trace meets the task and the
        finish was reported when it did.

    References
    ----------
    Eq. (8): ``G (o_ij^s -> phi_ji^s)``; Section IV-B (c), the service finish event.
    """
    server = str(q["to"])
    key = str(q.get("round") or q["name"])
    task = str(ctx.specs.get(str(q["name"]), {}).get("task") or q.get("task") or "")
    t_c = float(q["confirmed_at"])
    tol = ctx.tol
    # the server's own event-detection delay in a field run (verify.field)
    slack = ctx.finish_slack(server)
    prog = task_progress(ctx.traces[server], task, t_c, eps=tol.time_eps)
    reported = []
    if q.get("finished_at") is not None:
        reported.append(("summary finished_at", float(q["finished_at"])))
    for e in ctx.events_of_round(q, "service_done", agent=server):
        if e["t"] >= t_c - tol.time_eps:
            reported.append(("service_done event", float(e["t"])))
    reported = distinct_times(reported, tol.time_eps)
    v: list[Violation] = []
    opened: list[Violation] = []
    ctx_text = f"{key} ({task}) from {q.get('from')}, confirmed at {t_c:.3f} s"
    if prog.violated_at is not None and (prog.met_at is None or prog.violated_at < prog.met_at):
        v.append(
            Violation(
                server,
                prog.violated_at,
                "service task violated",
                None,
                f"{ctx_text}: the trace {prog.word()} can no longer satisfy it",
            )
        )
    for src, f in reported:
        if prog.met_at is None:
            v.append(
                Violation(
                    server,
                    f,
                    "service finish reported before the trace allows",
                    None,
                    f"{ctx_text}: {src} {f:.3f} s, but the trace {prog.word()} never meets "
                    f"it (verdict {prog.verdict_at(f)} at the finish, {prog.verdict} at the end)",
                )
            )
        elif f < prog.met_at - slack:
            v.append(
                Violation(
                    server,
                    f,
                    "service finish reported before the trace allows",
                    prog.met_at - f,
                    f"{ctx_text}: {src} {f:.3f} s, but the trace first meets it at "
                    f"{prog.met_at:.3f} s (earlier by {prog.met_at - f:.3f} s)",
                )
            )
        elif f > prog.met_at + slack:
            v.append(
                Violation(
                    server,
                    f,
                    "service finish reported late",
                    f - prog.met_at,
                    f"{ctx_text}: {src} {f:.3f} s, but the trace met it at {prog.met_at:.3f} s "
                    f"(later by {f - prog.met_at:.3f} s)",
                )
            )
    if not reported:
        if prog.met_at is not None and prog.met_at < ctx.t_end - slack - tol.lat:
            v.append(
                Violation(
                    server,
                    prog.met_at,
                    "service met but no finish reported",
                    None,
                    f"{ctx_text}: the trace meets it at {prog.met_at:.3f} s; no finish is logged",
                )
            )
        elif prog.violated_at is None:
            opened.append(
                Violation(
                    server,
                    ctx.t_end,
                    "service not finished by the end",
                    None,
                    f"{ctx_text}: the trace {prog.word()} is {prog.verdict} at {ctx.t_end:.2f} s",
                )
            )
    met = f"met at {prog.met_at:.2f} s" if prog.met_at is not None else prog.verdict
    rep = ", ".join(f"{src} {t:.2f} s" for src, t in reported) or "no finish reported"
    return CheckResult(
        name=f"service {key}",
        status=status_of(v, True, opened),
        summary=f"{task} for {q.get('from')} from {t_c:.2f} s: {met}; {rep}",
        details=(f"trace since confirmation: {prog.word()}",),
        violations=tuple(v),
        data={
            "round": key,
            "requester": q.get("from"),
            "task": task,
            "confirmed_at": t_c,
            "met_at": prog.met_at,
            "reported": [t for _, t in reported],
            "trace": list(prog.labels),
        },
        open=tuple(opened),
    )
