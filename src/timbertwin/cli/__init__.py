"""The ``timbertwin`` command: one sub-command per phase of the pipeline.

Each sub-command lives in its own module ``timbertwin.cli.<name>`` that defines
``add_parser(subparsers) -> argparse.ArgumentParser`` and ``run(args) -> int``.
Modules are imported lazily so that ``timbertwin --help`` works without the heavy
optional dependencies (MuJoCo, SQLAlchemy, matplotlib).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from timbertwin import __version__
from timbertwin.cli._common import HelpFormatter
from timbertwin.errors import TimbertwinError

#: sub-command name -> (module, one-line help). Order is the order in ``--help``.
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("timbertwin.cli.demo", "run the whole pipeline on the embedded defaults"),
    "design": ("timbertwin.cli.design", "generate a Michell truss, its joints and assembly plan"),
    "teach": ("timbertwin.cli.teach", "record a kinesthetic demonstration of the joint"),
    "learn": ("timbertwin.cli.learn", "fit a Cartesian DMP skill to a demonstration"),
    "assemble": ("timbertwin.cli.assemble", "execute an assembly plan in the cell"),
    "campaign": ("timbertwin.cli.campaign", "randomized executions of a skill over the workspace"),
    "report": ("timbertwin.cli.report", "figures and an HTML page for a stored campaign"),
    "serve": ("timbertwin.cli.serve", "the twin's HTTP API, live stream and web page"),
    "example": ("timbertwin.cli.example", "learn, re-pose and plot a skill (no simulator)"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="timbertwin",
        description="Robotic assembly of timber structures by learning from demonstration.",
        formatter_class=HelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"timbertwin {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module_name, help_text) in COMMANDS.items():
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as e:
            if e.name == module_name:
                continue  # sub-command not built yet
            # an optional dependency is missing: show the command, fail when run
            p = sub.add_parser(name, help=f"{help_text} (needs: pip install 'timbertwin[all]')")
            p.set_defaults(_missing=str(e))
            continue
        except ImportError as e:
            p = sub.add_parser(name, help=f"{help_text} (unavailable: {e})")
            p.set_defaults(_missing=str(e))
            continue
        p = module.add_parser(sub)
        p.formatter_class = HelpFormatter  # every command shows its defaults
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``timbertwin`` command; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    if getattr(args, "_missing", None):
        print(f"timbertwin {args.command}: missing dependency: {args._missing}", file=sys.stderr)
        return 2
    try:
        code: int = args._run(args)
    except TimbertwinError as e:
        print(f"timbertwin {args.command}: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"timbertwin {args.command}: interrupted; finished work is kept", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
