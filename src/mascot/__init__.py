"""mascot: multi-agent systems with contingent temporal tasks and prescribed formation
constraints.

A reference implementation of Guo, Bechlioulis, Kyriakopoulos and Dimarogonas, "Hybrid
Control of Multi-agent Systems with Contingent Temporal Tasks and Prescribed Formation
Constraints": LTL planning on the product of a transition system and a Büchi automaton
(Spot), online plan adaptation for service and formation requests, navigation-function and
prescribed-performance control, a deterministic simulator and a Zenoh runtime.
"""

from __future__ import annotations

import os
import sys

__version__ = __import__("importlib.metadata").metadata.version(__name__)  # pyproject's

try:  # Spot is the one dependency pip cannot always provide; say so once, clearly.
    import spot as _spot  # noqa: F401
except ImportError as _err:
    from .spot_adapter import SPOT_INSTALL_HINT as _HINT

    if os.path.basename(sys.argv[0] if sys.argv else "") == "mascot":
        sys.stderr.write(f"mascot: error: {_HINT}\n")
        raise SystemExit(2) from None
    from .errors import SpotUnavailableError as _SpotErr

    raise _SpotErr(_HINT) from _err

from .errors import (  # noqa: E402
    BarrierViolationError,
    FormulaError,
    InfeasibleTaskError,
    MascotError,
    ProtocolError,
    RunDirError,
    ScenarioError,
    SpotUnavailableError,
)
from .scenario import Scenario, load_scenario, parse_scenario  # noqa: E402
from .workspace import Region, Workspace  # noqa: E402

__all__ = [
    "__version__",
    "MascotError",
    "ScenarioError",
    "SpotUnavailableError",
    "FormulaError",
    "InfeasibleTaskError",
    "BarrierViolationError",
    "ProtocolError",
    "RunDirError",
    "Scenario",
    "load_scenario",
    "parse_scenario",
    "Region",
    "Workspace",
]
