"""The distributed runtime: every agent its own process, talking over Zenoh, running the
same :class:`~mascot.agent.Agent` as the in-process simulator (docs/runtime.md).

Modules, one job each:

* :mod:`~mascot.runtime.keys` -- the team's key expressions and the namespace gate;
* :mod:`~mascot.runtime.wire` -- JSON payloads and their pydantic schemas (gate 1);
* :mod:`~mascot.runtime.team` -- the team's rules from the scenario (gate 2);
* :mod:`~mascot.runtime.payloads` -- the agent's messages, results and observations as
  payloads, and back;
* :mod:`~mascot.runtime.radio` -- the world's radio: range, seeded drops and delays;
* :mod:`~mascot.runtime.transport` -- the transport interface and its two implementations;
* :mod:`~mascot.runtime.journal` -- an agent's observation journal (restart with memory);
* :mod:`~mascot.runtime.bus` -- the Zenoh adapter (the only module that imports ``zenoh``);
* :mod:`~mascot.runtime.agent_node`, :mod:`~mascot.runtime.world_node` -- the processes;
* :mod:`~mascot.runtime.options` -- the options ``mascot world`` and ``mascot launch`` share;
* :mod:`~mascot.runtime.auth` -- the team's secret and the payloads' authentication;
* :mod:`~mascot.runtime.launch` -- the supervisor of ``mascot launch``.

The ``agent``, ``world`` and ``launch`` commands are :mod:`mascot.cli.runtime` and
:mod:`mascot.cli.launch`: they parse the arguments and call this library, which never
imports the command line (``python -m mascot.runtime ...`` is ``mascot ...``).

Importing this package imports none of its modules (PEP 562: a name is imported on first
access, :mod:`mascot._lazy`), so ``mascot launch`` can start its fork server before it
imports the runtime (docs/performance.md, "Start-up"); the nodes and :mod:`~.bus` import
Zenoh.
"""

from .._lazy import load_lazy

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing
if TYPE_CHECKING:
    from .keys import KeyExprError as KeyExprError
    from .keys import Keys as Keys
    from .keys import parse_key as parse_key
    from .radio import RadioTransport as RadioTransport
    from .team import Team as Team
    from .wire import WireError as WireError

_LAZY: dict[str, str] = {
    "Keys": "keys",
    "KeyExprError": "keys",
    "parse_key": "keys",
    "RadioTransport": "radio",
    "Team": "team",
    "WireError": "wire",
}

__all__ = list(_LAZY)


def __getattr__(name: str) -> object:
    """Import a public name on first access (PEP 562)."""
    return load_lazy(__name__, _LAZY, globals(), name)


def __dir__() -> list[str]:
    """The public names, loaded or not."""
    return sorted(set(globals()) | set(__all__))
