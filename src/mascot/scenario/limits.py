"""Scenario limits: what a scenario file may ask for.

They keep every accepted file's cost bounded (the parse, the Spot translations,
``choose_k``, the simulation's memory); docs/scenario-format.md lists them.
"""

from __future__ import annotations

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_KEY_PARTS",
    "MAX_REGIONS",
    "MAX_AGENTS",
    "MAX_REQUESTS",
    "MAX_SAMPLES",
    "MAX_AGENT_SAMPLES",
    "MAX_TASK_CHARS",
    "MAX_NAME_CHARS",
    "MAX_TEXT_CHARS",
    "MAX_COORD",
    "MIN_LENGTH",
    "MAX_RATE",
    "MAX_K",
    "MAX_SPEED",
    "MAX_DT",
]

#: Largest scenario file read, in bytes (1 MiB). The largest scenario the other limits
#: allow is about 100 KB; tomllib reads roughly 0.1-1 MB/s, so the parse stays in seconds.
MAX_FILE_BYTES = 1 << 20
#: Most parts of a dotted key (``a.b.c`` has 3). tomllib's cost grows with the square of
#: a key's depth; the format itself never needs more than 2.
MAX_KEY_PARTS = 8
#: Most regions ``M``.
MAX_REGIONS = 200
#: Most agents ``N``.
MAX_AGENTS = 64
#: Most predefined requests.
MAX_REQUESTS = 256
#: Most control periods in a run, ``horizon / controller.dt``.
MAX_SAMPLES = 1_000_000
#: Most agent-periods in a run, ``N * horizon / controller.dt`` (each is a logged row).
MAX_AGENT_SAMPLES = 4_000_000
#: Longest LTL formula (a task), in characters.
MAX_TASK_CHARS = 1000
#: Longest region name, agent id or request name.
MAX_NAME_CHARS = 64
#: Longest ``name`` or ``description`` of the scenario.
MAX_TEXT_CHARS = 10_000
#: Largest absolute coordinate and length (m).
MAX_COORD = 1e4
#: Smallest radius of the workspace or a region (m).
MIN_LENGTH = 1e-3
#: Largest rate or gain (1/s): ``rate`` of Eq. (5), ``K_ij`` of Eq. (13).
MAX_RATE = 1e3
#: Largest navigation exponent k of Eq. (10).
MAX_K = 1e3
#: Largest speed cap (m/s).
MAX_SPEED = 1000.0
#: Largest control period ``controller.dt`` (s): it is also the log period, which
#: Section V's figures and the verifier's sample-level safety check need that fine.
MAX_DT = 0.01
