"""The options of a distributed run, defined once for ``mascot world`` and ``mascot launch``.

:class:`RunOptions` holds the fields the two commands share (the clock, the radio's fault
model, the horizon, the timeouts), validates them, and turns them back into command-line
arguments (the launcher passes them on to the world it starts).
:class:`~mascot.runtime.world_node.WorldOptions` and
:class:`~mascot.runtime.launch.LaunchOptions` extend it with what is their own.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, fields
from typing import Any

from ..errors import MascotError

__all__ = ["CLOCKS", "RunOptions"]

CLOCKS = ("lockstep", "realtime")


@dataclass(frozen=True, kw_only=True)
class RunOptions:
    """What ``mascot world`` and ``mascot launch`` share.

    Attributes
    ----------
    clock
        ``lockstep`` or ``realtime``.
    drop_rate, delay, seed
        The radio's fault model (:class:`~mascot.runtime.radio.RadioTransport`).
    jitter
        The radio's variable delay (s): each delivered message is late by a further amount
        drawn uniformly from ``[0, jitter]`` (seeded with ``seed``; 0: none).
    horizon
        Simulated seconds (default: the scenario's).
    figures
        Draw figures after a completed run.
    start_timeout
        Wall seconds to wait for every agent before the run starts.
    answer_timeout
        Wall seconds an agent that is up may take to answer its tick before it is taken
        for lost (default 10 in lockstep, 1 in realtime).
    pace
        Lockstep only: run at most this many times faster than real time (default: as fast
        as the agents answer).
    checkpoint
        Wall seconds between two writes of the run files while the run goes on (so that a
        world killed outright leaves the files of the part that ran); 0: never.
    """

    clock: str = "lockstep"
    drop_rate: float = 0.0
    delay: float = 0.0
    seed: int = 0
    jitter: float = 0.0
    horizon: float | None = None
    figures: bool = True
    start_timeout: float = 60.0
    answer_timeout: float | None = None
    pace: float | None = None
    checkpoint: float = 5.0

    def __post_init__(self) -> None:
        if self.clock not in CLOCKS:
            raise MascotError(f"--clock must be one of {', '.join(CLOCKS)}, got {self.clock!r}")
        if not 0.0 <= self.drop_rate < 1.0:
            raise MascotError(f"--drop-rate must be in [0, 1), got {self.drop_rate}")
        if not (math.isfinite(self.delay) and self.delay >= 0.0):
            raise MascotError(f"--delay must be finite and >= 0, got {self.delay}")
        if not (math.isfinite(self.jitter) and self.jitter >= 0.0):
            raise MascotError(f"--jitter must be finite and >= 0, got {self.jitter}")
        if not self.checkpoint >= 0.0:
            raise MascotError(f"--checkpoint must be >= 0, got {self.checkpoint}")
        for name in ("horizon", "start_timeout", "answer_timeout", "pace"):
            v = getattr(self, name)
            if v is not None and not v > 0:
                raise MascotError(f"--{name.replace('_', '-')} must be > 0, got {v}")

    @property
    def answer_limit(self) -> float:
        """The answer timeout in effect."""
        if self.answer_timeout is not None:
            return self.answer_timeout
        return 10.0 if self.clock == "lockstep" else 1.0

    def run_fields(self) -> dict[str, Any]:
        """The shared fields and their values (to build the other kind of options)."""
        return {f.name: getattr(self, f.name) for f in fields(RunOptions)}

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> dict[str, Any]:
        """The shared fields from parsed command-line arguments (``--no-figures`` is
        ``figures``); validated.

        Parameters
        ----------
        args
            The parsed command line.
        """
        kw: dict[str, Any] = {
            f.name: getattr(args, f.name) for f in fields(RunOptions) if f.name != "figures"
        }
        kw["figures"] = not args.no_figures
        cls(**kw)  # validate
        return kw

    def to_argv(self) -> list[str]:
        """The command-line arguments of the shared fields (those that differ from the
        defaults, and always the clock, the fault model and the start timeout)."""
        argv = ["--clock", self.clock, "--drop-rate", repr(self.drop_rate)]
        argv += ["--delay", repr(self.delay), "--seed", str(self.seed)]
        argv += ["--start-timeout", repr(self.start_timeout)]
        for name in ("horizon", "pace", "answer_timeout"):
            v = getattr(self, name)
            if v is not None:
                argv += [f"--{name.replace('_', '-')}", repr(v)]
        if self.jitter != RunOptions.jitter:
            argv += ["--jitter", repr(self.jitter)]
        if self.checkpoint != RunOptions.checkpoint:
            argv += ["--checkpoint", repr(self.checkpoint)]
        if not self.figures:
            argv.append("--no-figures")
        return argv
