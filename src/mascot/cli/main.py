"""``mascot``'s parser and entry point: global options, logging, dispatch, exit statuses.

Exit statuses: 0 success; 1 a verdict with violations (``mascot verify``, ``mascot run``,
``mascot demo``); 2 bad input, one line on standard error naming the file, the field and the
reason (every :class:`~mascot.errors.MascotError`, and argparse's usage errors); 130
interrupted. The distributed runtime's commands add their own (docs/runtime.md).
"""

from __future__ import annotations

import argparse
import gc
import os
import sys

from .registry import COMMANDS, Command, find

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing
if TYPE_CHECKING:
    from collections.abc import MutableMapping, Sequence
    from typing import Any

__all__ = ["build_parser", "main", "entry", "configure_logging", "one_blas_thread"]

_CONFIGURED = "_mascot_configured"


def _configure(parser: argparse.ArgumentParser, cmd: Command) -> None:
    if not getattr(parser, _CONFIGURED, False):
        cmd.add_arguments(parser)
        setattr(parser, _CONFIGURED, True)


class _LazySubParsers(argparse._SubParsersAction):  # type: ignore[type-arg,unused-ignore]
    """Sub-parsers whose arguments are added only for the command actually chosen, so
    that choosing one command imports only that command's module."""

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: Any,
        option_string: str | None = None,
    ) -> None:
        name = values[0]
        sub = self._name_parser_map.get(name)
        if sub is not None:
            _configure(sub, find(name))
        super().__call__(parser, namespace, values, option_string)


def _common_options(*, top: bool) -> argparse.ArgumentParser:
    """``-v`` and ``-q``, accepted before and after the command name."""
    p = argparse.ArgumentParser(add_help=False)
    default: Any = 0 if top else argparse.SUPPRESS
    g = p.add_argument_group("output")
    g.add_argument(
        "-v",
        "--verbose",
        action="count",
        default=default,
        help="more of mascot's log messages (-v info, -vv debug); other libraries stay quiet",
    )
    g.add_argument(
        "-q",
        "--quiet",
        action="count",
        default=default,
        help="print only errors (and what --json asks for)",
    )
    return p


class _Version(argparse.Action):
    """``--version``: the package version, read only when asked for (importlib.metadata
    is a tenth of a second of start-up)."""

    def __init__(self, option_strings: list[str], dest: str, **kw: object) -> None:
        super().__init__(option_strings, dest, nargs=0, help=str(kw.get("help", "")))

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: object,
        option_string: str | None = None,
    ) -> None:
        from .. import __version__

        sys.stdout.write(f"mascot {__version__}\n")  # on standard output, as argparse's
        parser.exit()


def build_parser(*, full: bool = False) -> argparse.ArgumentParser:
    """The ``mascot`` argument parser with every registered sub-command.

    Parameters
    ----------
    full
        Add every command's arguments now (for shell completion); by default a command's
        arguments, and its module, are loaded only when that command is parsed.

    Returns
    -------
    argparse.ArgumentParser
        The parser; ``args.command`` names the chosen command.
    """
    parser = argparse.ArgumentParser(
        prog="mascot",
        description="Multi-agent LTL planning with contingent service and formation requests.",
        parents=[_common_options(top=True)],
        epilog="exit status: 0 ok, 1 violations found, 2 bad input, 130 interrupted",
    )
    parser.add_argument("--version", action=_Version, help="show the version and exit")
    parser.register("action", "lazy_parsers", _LazySubParsers)
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", action="lazy_parsers"
    )
    common = _common_options(top=False)
    for cmd in COMMANDS:
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help, parents=[common])
        if full:
            _configure(p, cmd)
    return parser


def configure_logging(verbose: int, quiet: int, *, base: int = 0) -> int:
    """Log to standard error: mascot's loggers at the level asked, every other at WARNING.

    Parameters
    ----------
    verbose
        How many ``-v``: each lowers mascot's level by one step (info, then debug).
    quiet
        How many ``-q``: any makes every logger print errors only.
    base
        The command's own default in ``-v`` steps (1 for the long-running ``world`` and
        ``agent`` processes, whose start-up lines are at INFO).

    Returns
    -------
    int
        The level set on the ``mascot`` logger.
    """
    import logging  # here, not at start-up: `mascot --help` never logs

    steps = min(base + verbose, 2)
    level = logging.ERROR if quiet else logging.WARNING - 10 * steps
    root = logging.getLogger()
    if not root.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
        root.addHandler(handler)
    root.setLevel(logging.ERROR if quiet else logging.WARNING)
    logging.getLogger("mascot").setLevel(level)
    return level


#: Commands whose processes log their start-up at INFO by default.
_INFO_BY_DEFAULT = frozenset({"world", "agent"})


BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""The variables that set how many threads numpy's BLAS starts at import."""


def one_blas_thread(environ: MutableMapping[str, str]) -> None:
    """Ask numpy's BLAS for one thread, unless the user chose a number (``environ``, before
    numpy is imported; its child processes inherit it).

    mascot's arrays are small (a plan's product, a team's positions): BLAS's threads do
    not speed them up, but they start at numpy's import and spin on every core, so one
    ``mascot plan`` costs a third more CPU than its wall time and the workers of a sweep
    compete for the cores (docs/performance.md, "Campaigns").

    Parameters
    ----------
    environ
        The environment to set (``os.environ``).
    """
    for name in BLAS_THREADS:
        environ.setdefault(name, "1")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mascot`` console script (and of ``python -m mascot``).

    Parameters
    ----------
    argv
        The arguments after the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status.
    """
    one_blas_thread(os.environ)
    from ..errors import MascotError

    parser = build_parser()
    args = parser.parse_args(argv)
    args.verbose = getattr(args, "verbose", 0) or 0
    args.quiet = getattr(args, "quiet", 0) or 0
    configure_logging(args.verbose, args.quiet, base=1 if args.command in _INFO_BY_DEFAULT else 0)
    try:
        return find(args.command).run(args)
    except MascotError as err:
        print(f"mascot: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mascot: interrupted", file=sys.stderr)
        return 130


def entry() -> int:
    """The ``mascot`` console script and ``python -m mascot``: :func:`main`, and then every
    object the command left is frozen (``gc.freeze``) before the interpreter shuts down.

    The shutdown's garbage collections walk every object still alive, and a command
    leaves many (numpy's, pydantic's and the run's): 0.1 s after ``mascot plan`` of the
    case study, a third of the whole process (docs/performance.md, "Start-up"). Frozen,
    they are still freed as their modules are cleared, and ``atexit`` handlers (the Spot
    cache's write, logging's flush) still run; only cycles among them are left to the
    operating system. :func:`main` itself does not freeze, so that a program calling it
    (the tests) keeps collecting its garbage.

    Returns
    -------
    int
        The exit status.
    """
    status = main()
    gc.freeze()
    return status
