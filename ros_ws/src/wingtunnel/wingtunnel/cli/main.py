"""The ``wingtunnel`` command line: one sub-command per module in this package.

Each command module defines::

    HELP: str                                   # one line for ``wingtunnel --help``
    def add_arguments(p: argparse.ArgumentParser) -> None
    def run(args: argparse.Namespace) -> int

and is listed in :data:`COMMANDS`. Modules import their heavy dependencies inside ``run`` so that
``wingtunnel --help`` stays fast. A :class:`~wingtunnel.errors.WingtunnelError` raised anywhere becomes one
line on stderr and exit status 2, never a traceback; so does an ``OSError`` naming a file (``wingtunnel
design: error: out/s.npz: No such file or directory``).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from wingtunnel import __version__
from wingtunnel.errors import WingtunnelError

__all__ = ["COMMANDS", "main"]

# command name -> module (in wingtunnel.cli)
COMMANDS: dict[str, str] = {
    "modes": "modes",
    "flutter": "flutter",
    "design": "design",
    "cost-curves": "cost_curves",
    "session": "session",
    "node": "node",
    "replay": "replay",
    "bag": "bag",
    "bench": "bench",
    "report": "report",
    "safety-batch": "safety_batch",
    "stopper": "stopper",
    "security": "security",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wingtunnel",
        description="Aeroelastic wind-tunnel control stack: model, control design, sessions, bags.")
    parser.add_argument("--version", action="version", version=f"wingtunnel {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, modname in COMMANDS.items():
        try:
            mod = importlib.import_module(f"wingtunnel.cli.{modname}")
        except ModuleNotFoundError as exc:
            if exc.name == f"wingtunnel.cli.{modname}":
                continue  # command not built yet
            raise
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "_run", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except WingtunnelError as exc:
        print(f"wingtunnel {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"wingtunnel {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as exc:  # a file the command could not read or write (the up-front checks missed it)
        if exc.filename is None:
            raise
        print(f"wingtunnel {args.command}: error: {exc.filename}: {exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
