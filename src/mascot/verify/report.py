"""The verification report: violations, per-check results, per-agent results, the report.

Plain frozen values (STYLE.md, 3) with a JSON form (:meth:`Report.to_dict`) and a text
form (:meth:`Report.format_text`); nothing here reads files or judges anything.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

__all__ = ["Status", "Violation", "CheckResult", "AgentResult", "Report", "status_of"]

Status = Literal["pass", "fail", "pending"]
"""``pass``: holds (a good prefix, or an invariant that held throughout); ``fail``: at least
one violation; ``pending``: nothing violated, but the finite run cannot decide it (e.g. a
recurrence ``GF psi``, Section II-A)."""


@dataclass(frozen=True)
class Violation:
    """One thing the run did wrong.

    Attributes
    ----------
    agent
        The agent whose specification (7)-(9) or protocol duty is concerned (``""`` for a
        finding about the run as a whole, e.g. a claim of summary.json).
    t
        When (s from the start of the run).
    what
        What, in a few stable words (e.g. ``"sample in forbidden region"``).
    amount
        By how much, in the unit the detail names (m, s, mu/rho, ...), or ``None``.
    detail
        The specifics, one line.
    """

    agent: str
    t: float
    what: str
    amount: float | None
    detail: str

    def __post_init__(self) -> None:
        if not math.isfinite(self.t):
            raise ValueError(f"violation time t = {self.t} is not finite")
        if self.amount is not None and not math.isfinite(self.amount):
            raise ValueError(f"violation amount = {self.amount} is not finite")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "agent": self.agent,
            "t": self.t,
            "what": self.what,
            "amount": self.amount,
            "detail": self.detail,
        }

    def format_line(self) -> str:
        """``agent 3  t = 7.250 s  sample in forbidden region  by 0.1200  (detail)``."""
        by = "" if self.amount is None else f"  by {self.amount:.4g}"
        who = f"agent {self.agent}" if self.agent else "run"
        return f"{who}  t = {self.t:.3f} s  {self.what}{by}  ({self.detail})"


def _shown(c: CheckResult) -> str:
    """A check's status in the text report: ``PASS``, ``FAIL``, ``PENDING`` (an obligation
    open at the horizon) or ``UNDECIDED`` (status ``pending`` with nothing open: a
    recurrence ``GF psi`` or persistence ``FG psi`` no finite run decides)."""
    if c.status == "pending" and not c.open:
        return "UNDECIDED"
    return c.status.upper()


def status_of(
    violations: tuple[Violation, ...] | list[Violation],
    decided: bool,
    open_: tuple[Violation, ...] | list[Violation] = (),
) -> Status:
    """``fail`` with violations, else ``pending`` with open obligations or when not
    ``decided``, else ``pass``.

    Parameters
    ----------
    violations
        The violations found.
    decided
        Whether the run files decide the check (e.g. the horizon was long enough).
    open_
        Obligations still open at the end of the run.
    """
    if violations:
        return "fail"
    return "pass" if decided and not open_ else "pending"


@dataclass(frozen=True)
class CheckResult:
    """The verdict of one check of one agent.

    Attributes
    ----------
    name
        The check, e.g. ``"local task"``, ``"service S12#1"``, ``"formation F43#1"``,
        ``"messages"``, ``"requests sent"``, ``"replies"``, ``"log consistency"``.
    status
        ``pass`` / ``fail`` / ``pending``.
    summary
        One line: what was found.
    details
        Further lines (e.g. each conjunct of the local task with its verdict).
    violations
        The violations this check found.
    data
        JSON-ready facts (times, counts, maxima) for scripts.
    open
        Obligations still open at the horizon (a confirmed service not finished yet, a
        formation not released yet, a co-safe conjunct not met yet): neither met nor
        violated on the finite run, so ``pending`` (docs/verification.md, "Pending").
    """

    name: str
    status: Status
    summary: str
    details: tuple[str, ...] = ()
    violations: tuple[Violation, ...] = ()
    data: Mapping[str, Any] = field(default_factory=dict)
    open: tuple[Violation, ...] = ()

    def __post_init__(self) -> None:
        if self.status not in ("pass", "fail", "pending"):
            raise ValueError(f"status {self.status!r} is not pass, fail or pending")
        if bool(self.violations) != (self.status == "fail"):
            raise ValueError(
                f"check {self.name}: status {self.status} with {len(self.violations)} violations"
            )
        if self.open and self.status == "pass":
            raise ValueError(f"check {self.name}: status pass with {len(self.open)} open")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "name": self.name,
            "status": self.status,
            "summary": self.summary,
            "details": list(self.details),
            "violations": [v.to_dict() for v in self.violations],
            "data": dict(self.data),
            "open": [v.to_dict() for v in self.open],
        }


@dataclass(frozen=True)
class AgentResult:
    """Every check of one agent, in the order local task, services, formations, protocol,
    log consistency."""

    agent: str
    checks: tuple[CheckResult, ...]

    @property
    def ok(self) -> bool:
        """No check failed."""
        return all(c.status != "fail" for c in self.checks)

    def check(self, name: str) -> CheckResult:
        """The check called ``name`` (``KeyError`` if none).

        Parameters
        ----------
        name
            The check's name, e.g. ``local task``.
        """
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"agent": self.agent, "ok": self.ok, "checks": [c.to_dict() for c in self.checks]}


@dataclass(frozen=True)
class Report:
    """What :func:`mascot.verify.verify_run` found.

    Attributes
    ----------
    ok
        No violation at all (the exit status 0 of ``mascot verify``; pending obligations
        do not make it false).
    agents
        Per-agent results, in scenario order.
    violations
        Every violation, ordered by time, then agent.
    run_dir
        The run directory judged.
    t_end
        The last logged time (the horizon the verdicts refer to).
    tolerances
        The tolerances used (s, m), JSON-ready.
    pending
        Every obligation open at the horizon, ordered by time, then agent.
    run_checks
        Checks of the run as a whole (its claims about itself, the scenario it names).
    """

    ok: bool
    agents: tuple[AgentResult, ...]
    violations: list[Violation]
    run_dir: str = ""
    t_end: float = 0.0
    tolerances: Mapping[str, float] = field(default_factory=dict)
    pending: list[Violation] = field(default_factory=list)
    run_checks: tuple[CheckResult, ...] = ()

    def __post_init__(self) -> None:
        if self.ok != (not self.violations):
            raise ValueError(f"ok = {self.ok} with {len(self.violations)} violations")

    @property
    def status(self) -> Status:
        """The three-valued verdict: ``fail`` with a violation, else ``pending`` with an
        open obligation, else ``pass``."""
        return status_of(self.violations, True, self.pending)

    def verdict(self) -> dict[str, Any]:
        """summary.json's ``verdict`` object: ``ok``, ``violations`` (their number),
        ``pending`` (the number of open obligations) and ``status``."""
        return {
            "ok": self.ok,
            "violations": len(self.violations),
            "pending": len(self.pending),
            "status": self.status,
        }

    def agent(self, agent_id: str) -> AgentResult:
        """The results of one agent (``KeyError`` if none).

        Parameters
        ----------
        agent_id
            The agent id.
        """
        for a in self.agents:
            if a.agent == agent_id:
                return a
        raise KeyError(agent_id)

    def of(self, what: str) -> list[Violation]:
        """The violations whose ``what`` is ``what``.

        Parameters
        ----------
        what
            The kind of violation (a :class:`Violation`'s ``what``).
        """
        return [v for v in self.violations if v.what == what]

    def to_dict(self) -> dict[str, Any]:
        """The report as one JSON-ready object (``mascot verify --json``)."""
        return {
            "ok": self.ok,
            "status": self.status,
            "run_dir": self.run_dir,
            "t_end": self.t_end,
            "tolerances": dict(self.tolerances),
            "violations": [v.to_dict() for v in self.violations],
            "pending": [v.to_dict() for v in self.pending],
            "run_checks": [c.to_dict() for c in self.run_checks],
            "agents": [a.to_dict() for a in self.agents],
        }

    def format_text(self) -> str:
        """A human report: per agent each check with its verdict, then one line per violation."""
        head = "OK" if self.ok else f"{len(self.violations)} violation(s)"
        if self.pending:
            head += f", {len(self.pending)} obligation(s) PENDING at the horizon"
        undecided = sum(c.status == "pending" for a in self.agents for c in a.checks)
        if undecided:
            head += f"; {undecided} check(s) undecided"
        lines = [f"verification of {self.run_dir or 'run'} (up to {self.t_end:.2f} s): {head}"]
        checks = [c for a in self.agents for c in a.checks] + list(self.run_checks)
        width = max((len(c.name) for c in checks), default=10)
        if self.run_checks:
            lines.append("")
            lines.append(
                "run: " + ("ok" if all(c.status != "fail" for c in self.run_checks) else "VIOLATED")
            )
            for c in self.run_checks:
                lines.append(f"  {c.name:<{width}}  {_shown(c):<9}  {c.summary}")
                lines.extend(f"  {'':<{width}}             {d}" for d in c.details)
        for a in self.agents:
            lines.append("")
            lines.append(f"agent {a.agent}: {'ok' if a.ok else 'VIOLATED'}")
            for c in a.checks:
                lines.append(f"  {c.name:<{width}}  {_shown(c):<9}  {c.summary}")
                lines.extend(f"  {'':<{width}}             {d}" for d in c.details)
        if self.violations:
            lines.append("")
            lines.append("violations:")
            lines.extend(f"  {v.format_line()}" for v in self.violations)
        if self.pending:
            lines.append("")
            lines.append("pending at the horizon (neither met nor violated):")
            lines.extend(f"  {v.format_line()}" for v in self.pending)
        return "\n".join(lines)
