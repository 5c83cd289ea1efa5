"""The one registry of ``mascot`` sub-commands.

Each entry names a command, its one-line help and the module that implements it; that
module is imported only when its command is chosen (or when the whole parser is built, for
shell completion), so ``mascot --help`` and ``mascot plan`` import nothing they do not use.
The module provides ``configure(parser)`` (adds the command's arguments) and
``run(args) -> int`` (the exit status); other attribute names may be given per entry.

To add a command, write its module and append one :class:`Command` to :data:`COMMANDS`.
"""

from __future__ import annotations

import importlib

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing
if TYPE_CHECKING:
    import argparse
    from collections.abc import Callable

    Configure = Callable[[argparse.ArgumentParser], None]
    Handler = Callable[[argparse.Namespace], int]

__all__ = ["Command", "COMMANDS", "find"]


class Command:
    """One sub-command of ``mascot``.

    Attributes
    ----------
    name
        The command's name (``mascot NAME``).
    help
        One line for ``mascot --help`` (also the command's description).
    module
        The module that implements it, imported on first use.
    configure
        The name of its ``configure(parser) -> None`` in ``module``.
    handler
        The name of its ``run(args) -> int`` in ``module``.
    """

    # a plain class, not a dataclass: dataclasses and inspect cost `mascot --help` ~10 ms
    __slots__ = ("name", "help", "module", "configure", "handler")

    def __init__(
        self, name: str, help: str, module: str, configure: str = "configure", handler: str = "run"
    ) -> None:
        self.name = name
        self.help = help
        self.module = module
        self.configure = configure
        self.handler = handler

    def __repr__(self) -> str:
        return f"Command({self.name!r}, module={self.module!r})"

    def _attr(self, name: str) -> object:
        return getattr(importlib.import_module(self.module), name)

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Add the command's arguments to ``parser`` (imports :attr:`module`).

        Parameters
        ----------
        parser
            The subcommand's parser.
        """
        fn: Configure = self._attr(self.configure)  # type: ignore[assignment]
        fn(parser)

    def run(self, args: argparse.Namespace) -> int:
        """Run the command on parsed ``args``; return its exit status.

        Parameters
        ----------
        args
            The parsed command line.
        """
        fn: Handler = self._attr(self.handler)  # type: ignore[assignment]
        return fn(args)


COMMANDS: tuple[Command, ...] = (
    Command("plan", "print each agent's initial plan (Section IV-D1)", "mascot.cli.plan"),
    Command("run", "simulate a scenario and write its output files", "mascot.cli.run"),
    Command(
        "verify",
        "judge a recorded run against every agent's specification (7)-(9)",
        "mascot.cli.verify",
    ),
    Command("figures", "draw the figures of an existing run directory", "mascot.cli.figures"),
    Command(
        "generate",
        "write a random scenario in which every request happens (same seed, same file)",
        "mascot.cli.generate",
    ),
    Command("export", "write a run as a ROS 2 bag in MCAP (docs/export.md)", "mascot.cli.export"),
    Command(
        "sweep",
        "run an experiment campaign on every core or a Dask cluster (docs/campaigns.md)",
        "mascot.cli.sweep",
    ),
    Command(
        "bench", "benchmarks: plan, replan or sim (docs/performance.md)", "mascot.cli.benchmark"
    ),
    Command(
        "demo",
        "run the paper's case study (Section V) into ./out/case_study",
        "mascot.cli.run",
        configure="configure_demo",
        handler="run_demo",
    ),
    # The distributed runtime's commands: their parsing and printing here, the runtime a
    # library they call.
    Command(
        "agent",
        "run one agent as a process on the team's Zenoh network (docs/runtime.md)",
        "mascot.cli.runtime",
        configure="configure_agent",
        handler="cmd_agent",
    ),
    Command(
        "world",
        "run the world of a distributed run: dynamics, radio, clock, records",
        "mascot.cli.runtime",
        configure="configure_world",
        handler="cmd_world",
    ),
    Command(
        "launch",
        "start a world and one process per agent here; write the run files",
        "mascot.cli.launch",
        configure="configure_launch",
        handler="cmd_launch",
    ),
    # Field mode: robots without a world (docs/runtime.md, "Field mode").
    Command(
        "robot",
        "run one robot in field mode: its agent, its port, peer-to-peer Zenoh (docs/runtime.md)",
        "mascot.cli.field",
        configure="configure_robot",
        handler="cmd_robot",
    ),
    Command(
        "field",
        "run the whole team here in field mode (sim ports); merge the journals into run files",
        "mascot.cli.field",
        configure="configure_field",
        handler="cmd_field",
    ),
    Command(
        "record",
        "record a field team from the network, or merge journals into run files (--merge)",
        "mascot.cli.field",
        configure="configure_record",
        handler="cmd_record",
    ),
    Command(
        "ros2-standin",
        "a ROS 2 robot stand-in on rmw_zenoh: odom out, cmd_vel in (docs/robots.md)",
        "mascot.cli.ros2",
        configure="configure_standin",
        handler="cmd_standin",
    ),
    Command(
        "completion",
        "print a shell completion script: mascot completion bash|zsh|tcsh",
        "mascot.cli.completion",
    ),
)
"""Every sub-command, in the order ``mascot --help`` lists them."""


def find(name: str) -> Command:
    """The registered command called ``name``.

    Parameters
    ----------
    name
        A command name.

    Raises
    ------
    KeyError
        No such command.
    """
    for c in COMMANDS:
        if c.name == name:
            return c
    raise KeyError(name)
