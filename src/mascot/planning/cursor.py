"""Following a plan: which region is next, given the regions reached so far (Eq. (22))."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from .search import Plan

__all__ = ["PlanCursor"]


@dataclass(frozen=True)
class PlanCursor:
    """Position in the plan ``tau = prefix (suffix)^omega``.

    ``index`` counts the regions reached so far: ``prefix[index]`` is next while
    ``index < len(prefix)``, then the suffix repeats (the goal sequence of Eq. (22)).

    Examples
    --------
    >>> import mascot
    >>> plan = mascot.plan_agent(mascot.load_case_study(), "1")  # starts in R2
    >>> plan.prefix, plan.suffix
    (('R5', 'R6'), ('R3', 'R6'))
    >>> cursor = PlanCursor(plan)
    >>> [cursor.goal_at(k) for k in range(6)]
    ['R5', 'R6', 'R3', 'R6', 'R3', 'R6']
    >>> cursor.reached().next_goal, cursor.reached().remaining()
    ('R6', {'prefix': ['R6'], 'suffix': ['R3', 'R6']})
    """

    plan: Plan
    index: int = 0

    def goal_at(self, k: int) -> str:
        """The ``k``-th goal region of the unrolled plan.

        Parameters
        ----------
        k
            The index into the unrolled goal sequence (0 is the first goal).
        """
        pre, suf = self.plan.prefix, self.plan.suffix
        if k < len(pre):
            return pre[k]
        return suf[(k - len(pre)) % len(suf)]

    @cached_property
    def next_goal(self) -> str:
        """The region to reach next (asked every control period; a cursor never moves)."""
        return self.goal_at(self.index)

    @property
    def in_suffix(self) -> bool:
        """Whether the prefix has been completed."""
        return self.index >= len(self.plan.prefix)

    def reached(self) -> PlanCursor:
        """The cursor after reaching :attr:`next_goal`."""
        nxt = self.index + 1
        pre, suf = len(self.plan.prefix), len(self.plan.suffix)
        if nxt >= pre + suf:  # keep the index small: fold completed loops
            nxt = pre + (nxt - pre) % suf
        return PlanCursor(self.plan, nxt)

    def remaining(self) -> dict[str, list[str]]:
        """``{"prefix": [...], "suffix": [...]}``: what is still to be reached from here."""
        pre, suf = self.plan.prefix, self.plan.suffix
        if self.index < len(pre):
            return {"prefix": list(pre[self.index :]), "suffix": list(suf)}
        k = (self.index - len(pre)) % len(suf)
        return (
            {"prefix": list(suf[k:]), "suffix": list(suf)}
            if k
            else {
                "prefix": [],
                "suffix": list(suf),
            }
        )
