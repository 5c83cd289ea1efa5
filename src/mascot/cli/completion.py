"""``mascot completion bash|zsh|tcsh``: print a shell completion script (shtab).

Install, e.g. for bash::

    mascot completion bash > ~/.local/share/bash-completion/completions/mascot

for zsh: ``mascot completion zsh > "${fpath[1]}/_mascot"`` (README, "Shell completion").
"""

from __future__ import annotations

import argparse

__all__ = ["configure", "run", "SHELLS"]

SHELLS = ("bash", "zsh", "tcsh")


def configure(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot completion``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.add_argument("shell", choices=SHELLS, help="the shell to complete for")


def run(args: argparse.Namespace) -> int:
    """Print the completion script of the whole ``mascot`` parser for ``args.shell``.

    Parameters
    ----------
    args
        The parsed command line.
    """
    import shtab

    from .main import build_parser

    print(shtab.complete(build_parser(full=True), shell=args.shell))
    return 0
