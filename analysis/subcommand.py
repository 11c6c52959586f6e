"""Run one `sqkf` subcommand on its own (``python -m analysis.<module> ...``), with the CLI's error rules.

Bad arguments print one line and exit with status 2; a project error (`SQKFError`) prints ``sqkf NAME: error:
...`` and returns 2, exactly as under ``sqkf NAME``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from sqkf.errors import SQKFError


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"{self.prog}: error: {message}; see --help", file=sys.stderr)
        sys.exit(2)


def run_standalone(name: str, register: Callable[[argparse._SubParsersAction], object],
                   argv: Sequence[str] | None = None,
                   rewrite: Callable[[list[str]], list[str]] | None = None) -> int:
    """Parse ``sqkf NAME ARGV`` with the subcommand's own `register` and run it.

    Args:
        name: The subcommand ("plot", "video", ...).
        register: Adds the subcommand to a subparsers object.
        argv: The arguments after the subcommand (default: ``sys.argv[1:]``).
        rewrite: Rewrites the whole argument list before parsing (e.g. a legacy short form).
    """
    parser = OneLineParser(prog="sqkf")
    register(parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser))
    args_list = [name, *(sys.argv[1:] if argv is None else argv)]
    args = parser.parse_args(rewrite(args_list) if rewrite is not None else args_list)
    try:
        return int(args.func(args) or 0)
    except SQKFError as exc:
        print(f"sqkf {name}: error: {exc}", file=sys.stderr)
        return 2
