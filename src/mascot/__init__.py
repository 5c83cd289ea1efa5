"""mascot: multi-agent systems with contingent temporal tasks and prescribed formation
constraints.

A reference implementation of Guo, Bechlioulis, Kyriakopoulos and Dimarogonas, "Hybrid
Control of Multi-agent Systems with Contingent Temporal Tasks and Prescribed Formation
Constraints": LTL planning on the product of a transition system and a Büchi automaton
(Spot), online plan adaptation for service and formation requests, navigation-function and
prescribed-performance control, a deterministic simulator and a Zenoh runtime.

The common path is flat (docs/library.md)::

    import mascot

    sc = mascot.load_scenario("scenarios/paper_case_study.toml")  # or build_scenario(...)
    plans = mascot.plan_scenario(sc)          # Section IV-D1, the scenario's objective
    result = mascot.simulate(sc)              # in memory: the run's RunRecord
    report = mascot.verify_run(result)        # (7)-(9), no files needed
    mascot.snapshot_panels(result, (4.2, 10.5))  # Figure 3
    mascot.write_outputs(result, "out/run")   # the files of docs/outputs.md

Every name is imported on first use (PEP 562), so ``import mascot`` loads neither numpy,
pydantic, Spot nor matplotlib; only the exception classes are imported eagerly.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import os
import sys

from ._lazy import load_lazy
from .errors import BarrierViolationError as BarrierViolationError
from .errors import FormulaError as FormulaError
from .errors import InfeasibleTaskError as InfeasibleTaskError
from .errors import MascotError as MascotError
from .errors import ProtocolError as ProtocolError
from .errors import RunDirError as RunDirError
from .errors import ScenarioError as ScenarioError
from .errors import SpotUnavailableError as SpotUnavailableError

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing (~30 ms)


def _spot_missing() -> bool:
    """Whether ``import spot`` would fail to find Spot, without importing it (~0.3 s)."""
    if "spot" in sys.modules:  # None there means "not importable" (as importlib.util says)
        return sys.modules["spot"] is None
    return importlib.machinery.PathFinder.find_spec("spot") is None


# Spot is the one dependency pip cannot always provide: say so once, clearly, at import.
if _spot_missing():
    from .spot_adapter import SPOT_INSTALL_HINT as _HINT

    if os.path.basename(sys.argv[0] if sys.argv else "") == "mascot":
        sys.stderr.write(f"mascot: error: {_HINT}\n")
        raise SystemExit(2) from None
    raise SpotUnavailableError(_HINT)

if TYPE_CHECKING:  # what the lazy names below are, for type checkers and IDEs
    from .api import as_record as as_record
    from .api import build_scenario as build_scenario
    from .api import check_scenario as check_scenario
    from .api import load_case_study as load_case_study
    from .api import plan_agent as plan_agent
    from .api import plan_scenario as plan_scenario
    from .api import render_all as render_all
    from .api import to_pandas as to_pandas
    from .api import to_record as to_record
    from .api import verify_run as verify_run
    from .planning import Plan as Plan
    from .planning import plan_task as plan_task
    from .run import RunFrames as RunFrames
    from .run import RunRecord as RunRecord
    from .run import Summary as Summary
    from .run import load_run as load_run
    from .scenario import AgentSpec as AgentSpec
    from .scenario import ControllerSpec as ControllerSpec
    from .scenario import PlannerSpec as PlannerSpec
    from .scenario import RegionSpec as RegionSpec
    from .scenario import RequestSpec as RequestSpec
    from .scenario import Scenario as Scenario
    from .scenario import TriggerAt as TriggerAt
    from .scenario import WorkspaceSpec as WorkspaceSpec
    from .scenario import load_scenario as load_scenario
    from .scenario import parse_scenario as parse_scenario
    from .sim import RunResult as RunResult
    from .sim import simulate as simulate
    from .sim import write_outputs as write_outputs
    from .verify import Report as Report
    from .viz import animate as animate
    from .viz import engagement_chart as engagement_chart
    from .viz import formation_error as formation_error
    from .viz import snapshot_panels as snapshot_panels
    from .workspace import Region as Region
    from .workspace import Workspace as Workspace

# name -> module that defines it; imported by __getattr__ on first access.
_LAZY: dict[str, str] = {
    # building or loading a scenario (Section III, docs/scenario-format.md)
    "Scenario": "scenario",
    "WorkspaceSpec": "scenario",
    "RegionSpec": "scenario",
    "AgentSpec": "scenario",
    "RequestSpec": "scenario",
    "TriggerAt": "scenario",
    "ControllerSpec": "scenario",
    "PlannerSpec": "scenario",
    "load_scenario": "scenario",
    "parse_scenario": "scenario",
    "build_scenario": "api",
    "check_scenario": "api",
    "load_case_study": "api",
    "Region": "workspace",
    "Workspace": "workspace",
    # planning (Section IV-D1)
    "plan_task": "planning",
    "plan_agent": "api",
    "plan_scenario": "api",
    "Plan": "planning",
    # simulating and writing
    "simulate": "sim",
    "RunResult": "sim",
    "write_outputs": "sim",
    "to_record": "api",
    # reading, verifying, drawing
    "load_run": "run",
    "RunRecord": "run",
    "Summary": "run",
    "as_record": "api",
    "verify_run": "api",
    "Report": "verify",
    "render_all": "api",
    "snapshot_panels": "viz",
    "engagement_chart": "viz",
    "formation_error": "viz",
    "animate": "viz",
    "to_pandas": "api",
    "RunFrames": "run",
}

# The public names: the package's version, the errors (imported above) and the lazy
# table's. Type checkers read the TYPE_CHECKING imports and the errors' import (their
# "X as X" form re-exports X); tests/test_control_docs.py checks them against this.
_EAGER = (
    "__version__",
    "BarrierViolationError",
    "FormulaError",
    "InfeasibleTaskError",
    "MascotError",
    "ProtocolError",
    "RunDirError",
    "ScenarioError",
    "SpotUnavailableError",
)
if not TYPE_CHECKING:
    __all__ = [*_EAGER, *_LAZY]


def __getattr__(name: str) -> object:
    """Import a public name of the flat API on first access (PEP 562)."""
    if name == "__version__":
        # pyproject's version, read on first use: importlib.metadata costs ~0.1 s of
        # start-up that only `mascot --version` needs
        from importlib.metadata import version

        globals()["__version__"] = value = version(__name__)
        return value
    return load_lazy(__name__, _LAZY, globals(), name)


def __dir__() -> list[str]:
    """The public names, loaded or not (for ``dir()`` and tab completion)."""
    return sorted(set(globals()) | set(_EAGER) | set(_LAZY))
