"""``verify_run``: judge a run directory against every agent's specification (7)-(9)."""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Mapping
from dataclasses import asdict
from typing import Any

import numpy as np

from ..run.record import RunRecord
from .consistency import check_consistency, check_reported_faults
from .context import RunContext, Tolerances
from .formations import check_formations
from .kinematics import check_trajectory
from .local import check_local_task
from .precision import TIME_QUANTUM
from .protocol import ProtocolChecks, check_protocol
from .records import check_records
from .report import AgentResult, CheckResult, Report, Violation, status_of
from .services import check_services
from .specification import check_specification, load_original

__all__ = ["verify_run", "verify_record", "check_claims"]

log = logging.getLogger(__name__)

_CLAIM = "run's claim about itself implausible"


def check_claims(ctx: RunContext) -> CheckResult:
    """The run check ``claims``: what summary.json says of the run as a whole against the
    scenario and the samples: its ``dt`` and ``runtime.delay`` (never used as tolerances,
    :mod:`~mascot.verify.context`), its ``horizon`` (at most the scenario's: a shortened
    run is judged as a run of that horizon, a longer claim is a finding), and the log
    period the samples show (a ``dt`` larger than the sample spacing is a finding).

    Parameters
    ----------
    ctx
        The run.

    Returns
    -------
    CheckResult
        ``pass``, or ``fail`` with one finding per implausible claim.
    """
    findings = list(ctx.claims.findings)
    eps = ctx.tol.time_eps
    h = ctx.run.summary.horizon
    if h is not None and abs(float(h) - ctx.horizon) > eps:
        # a shorter horizon is the run's own (a shortened run); a longer one, or none that
        # is a positive number, is not borne out by the scenario
        findings.append(
            (
                "horizon",
                f"summary.json horizon = {h!r} s, longer than the scenario's "
                f"{ctx.scenario_horizon:g} s (a run may be shorter, never longer)",
            )
        )
    late = [float(e["t"]) for e in ctx.run.events if float(e["t"]) > ctx.horizon + ctx.dt + eps]
    if late:
        findings.append(
            (
                "horizon",
                f"summary.json horizon = {ctx.horizon:g} s, but events.jsonl logs "
                f"{len(late)} event(s) after it, the last at {max(late):.3f} s",
            )
        )
    steps = [np.diff(tr.t) for tr in ctx.run.trajectories.values() if len(tr) > 1]
    spacing = float(np.median(np.concatenate(steps))) if steps else ctx.dt
    # a field robot samples every period of its own clock, some periods late or thinned:
    # its spacing is at least about a period (the start of each jitters: the median step
    # falls a little either side of dt; 10 % below it is still "a period") and at most the
    # age bound; its stamps are each written rounded (TIME_QUANTUM), so a difference of
    # two is off by up to two quanta
    field = ctx.field
    q = 2.0 * TIME_QUANTUM
    off = (
        abs(spacing - ctx.dt) > eps
        if field is None
        else not 0.9 * ctx.dt - field.clock_sync - q - eps <= spacing <= field.age_bound + q + eps
    )
    if off:
        findings.append(
            (
                "controller.dt",
                f"the log period is {ctx.dt:g} s but the samples are {spacing:g} s apart (median)",
            )
        )
    v = tuple(Violation("", 0.0, _CLAIM, None, f"{k}: {d}") for k, d in findings)
    return CheckResult(
        "claims",
        status_of(v, True),
        "dt, runtime.delay, horizon and the sample spacing agree with the scenario"
        if not v
        else f"{len(v)} implausible claim(s)",
        violations=v,
        data={
            "sample_spacing": spacing,
            "log_period": ctx.dt,
            "latency": ctx.tol.lat,
            **({} if field is None else {"field": field.as_dict()}),
        },
        details=()
        if field is None
        else (
            f"field run: hosts' clocks within {field.clock_sync:g} s of each other, samples "
            f"at most {field.age_bound:g} s apart; positions known within "
            f"{field.position_slack:.4g} m at another robot's time, events within "
            f"{field.time_slack:.4g} s of their samples, at worst (each check uses the "
            'two robots\' own slack at its time; docs/verification.md, "Field runs")',
        ),
    )


def verify_record(
    run: RunRecord,
    *,
    tolerances: Tolerances | None = None,
    scenario: Mapping[str, Any] | None = None,
    run_checks: tuple[CheckResult, ...] = (),
) -> Report:
    """Judge an already loaded run (see :func:`verify_run`).

    Parameters
    ----------
    run
        The loaded run.
    tolerances
        Slack of the comparisons; default :class:`Tolerances`.
    scenario
        The resolved scenario to judge against (default: summary.json's).
    run_checks
        Run checks already made (e.g. the scenario comparison), reported first.

    Returns
    -------
    Report
    """
    t0 = time.perf_counter()
    ctx = RunContext.of(run, tolerances, scenario=scenario)
    proto = ProtocolChecks(ctx)
    agents = []
    for a in ctx.agents:
        checks = [check_local_task(ctx, a), check_trajectory(ctx, a)]
        checks += check_services(ctx, a)
        checks += check_formations(ctx, a)
        checks += check_protocol(ctx, a, proto)
        checks.append(check_consistency(ctx, a))
        checks.append(check_reported_faults(ctx, a))
        agents.append(AgentResult(a, tuple(checks)))
    runs = (*run_checks, check_claims(ctx), check_records(ctx))
    order = {a: k for k, a in enumerate(ctx.agents)}

    def key(v: Violation) -> tuple[float, int, str]:
        return (v.t, order.get(v.agent, -1), v.what)

    every = [c for ar in agents for c in ar.checks] + list(runs)
    violations = sorted((v for c in every for v in c.violations), key=key)
    pending = sorted((v for c in every for v in c.open), key=key)
    tol = {k: float(v) for k, v in asdict(ctx.tol).items() if v is not None}
    # the rounding the files carry, which widens the log-consistency slack (precision.py)
    tol.update({f"rounding_{k}": v for k, v in ctx.precision.as_dict().items()})
    if ctx.field is not None:
        tol.update({f"field_{k}": v for k, v in ctx.field.as_dict().items()})
    log.info(
        "verified %s in %.3f s: %d violation(s), %d pending",
        run.run_dir,
        time.perf_counter() - t0,
        len(violations),
        len(pending),
    )
    return Report(
        ok=not violations,
        agents=tuple(agents),
        violations=violations,
        run_dir=str(run.run_dir),
        t_end=ctx.t_end,
        tolerances=tol,
        pending=pending,
        run_checks=runs,
    )


def verify_run(
    run_dir: str | os.PathLike[str],
    *,
    tolerances: Tolerances | None = None,
    scenario: str | os.PathLike[str] | None = None,
) -> Report:
    """Judge a run from its files alone: summary.json, trajectory.csv, events.jsonl and
    formation.csv (docs/outputs.md, read with :func:`mascot.run.read.load_run`).

    Per agent ``i``: the local task ``phi_i^1`` on its region trace (check 1), its
    trajectory against the scenario (start, coverage, speed), every service it confirmed
    (Eq. (8), check 2), every formation it led (Eq. (9), check 3), the protocol of Section
    IV-C (check 4), the agreement of the files with each other, and its reported faults;
    for the run, its claims about itself. docs/verification.md describes each check.

    Parameters
    ----------
    run_dir
        The run directory (simulated, distributed, or logged from robots).
    tolerances
        Slack of the comparisons; default :class:`Tolerances` (one log period).
    scenario
        The original scenario file: summary.json's scenario is compared with it (each
        difference a finding) and the run is judged against the original.

    Returns
    -------
    Report
        ``ok`` when nothing is violated; ``pending`` lists the obligations open at the
        horizon.

    Raises
    ------
    RunDirError
        A file is missing or unreadable, or summary.json lacks what the checks need.
    """
    from ..run.read import load_run  # the one function of verify that reads files

    run = load_run(run_dir)
    if scenario is None:
        return verify_record(run, tolerances=tolerances)
    spec = check_specification(run.scenario, scenario)
    return verify_record(
        run, tolerances=tolerances, scenario=load_original(scenario), run_checks=(spec,)
    )
