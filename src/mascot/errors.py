"""The exception tree of mascot.

Every failure mascot reports is a :class:`MascotError`. The command line turns one into
a single line on standard error and exit status 2 (bad input) without a traceback.
"""

from __future__ import annotations

__all__ = [
    "MascotError",
    "ScenarioError",
    "WorkspaceError",
    "SpotUnavailableError",
    "FormulaError",
    "InfeasibleTaskError",
    "BarrierViolationError",
    "ProtocolError",
    "RunDirError",
]


_MAX_PART = 2000


def _one_line(text: str) -> str:
    """``text`` on one line (line breaks become spaces), cut to a readable length."""
    flat = " ".join(text.splitlines())
    return flat if len(flat) <= _MAX_PART else flat[: _MAX_PART - 3] + "..."


class MascotError(Exception):
    """Root of every error mascot raises on purpose."""


class ScenarioError(MascotError, ValueError):
    """A scenario file is unreadable or invalid.

    Parameters
    ----------
    path
        The file (or ``"<scenario>"`` for an in-memory scenario).
    field
        Where in the file: a dotted path such as ``agents[2].neighbors`` or a name such as
        ``agent 3`` or ``request S12``; empty when the whole file is concerned.
    reason
        What is wrong, in one line.
    """

    def __init__(self, path: str, field: str, reason: str) -> None:
        self.path = _one_line(str(path))
        self.field = _one_line(field)
        self.reason = _one_line(reason)
        where = f"{self.path}: {self.field}: " if field else f"{self.path}: "
        super().__init__(where + self.reason)


class WorkspaceError(MascotError, ValueError):
    """A workspace that violates Section III-A (regions strictly inside ``pi_B``, disjoint).

    Raised where a :class:`~mascot.workspace.Workspace` is made; a scenario file reports it
    as a :class:`ScenarioError` naming the file.

    Parameters
    ----------
    field
        Where: ``workspace.radius``, ``regions[3] (R3)``, ``regions``.
    reason
        What is wrong, in one line.
    """

    def __init__(self, field: str, reason: str) -> None:
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}")


class SpotUnavailableError(MascotError, ImportError):
    """Spot's Python bindings cannot be imported."""


class FormulaError(MascotError, ValueError):
    """An LTL formula Spot cannot parse, or one outside the fragment a use requires."""


class InfeasibleTaskError(MascotError):
    """No accepting run exists: the task (with its requests) cannot be met on this workspace.

    Parameters
    ----------
    agent
        The agent whose task is infeasible (``None`` for a bare planning call).
    formula
        The formula (or a description of the intersection) that has no accepting run.
    """

    def __init__(self, agent: str | None, formula: str, detail: str = "") -> None:
        self.agent = agent
        self.formula = formula
        extra = f" ({detail})" if detail else ""
        self.reason = f"task '{formula}' is infeasible: no accepting run exists{extra}"
        who = f"agent {agent}: " if agent is not None else ""
        super().__init__(who + self.reason)


class BarrierViolationError(MascotError, ArithmeticError):
    """A prescribed-performance barrier was reached in the numerics (mu-hat >= 1).

    The theory of Lemma 2 excludes it; a too coarse discretisation can cause it. It is
    reported instead of letting ``log(1 / (1 - mu_hat))`` produce NaN or infinity.
    """

    def __init__(self, leader: str, follower: str, t: float, mu_hat: float) -> None:
        self.leader = leader
        self.follower = follower
        self.t = t
        self.mu_hat = mu_hat
        super().__init__(
            f"formation {leader}->{follower}: normalised error mu/rho = {mu_hat:.6g} reached 1 "
            f"at t = {t:.4f} s (Eq. (14) undefined); reduce the control period"
        )


class ProtocolError(MascotError):
    """A message or request that breaks the rules of Section IV-C."""


class RunDirError(MascotError, ValueError):
    """A run directory (for ``mascot verify``) is missing files or holds unreadable ones."""
