"""`sqkf recording recover FILE` and `sqkf recording info FILE`: salvage and summarize MCAP recordings.

Bad input (a missing file, a file that is not MCAP) raises :class:`~analysis.io.recording.RecordingError`,
which ``sqkf`` prints in one line before exiting with status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def default_recovered_path(src: Path) -> Path:
    """``run.mcap`` → ``run.recovered.mcap`` beside it."""
    return src.with_name(f"{src.stem}.recovered{src.suffix or '.mcap'}")


def cmd_recover(args: argparse.Namespace) -> int:
    """Salvage every complete chunk of FILE into OUT (default FILE.recovered.mcap); print what was kept."""
    from analysis.io.recording import recover

    src = Path(args.file)
    dst = Path(args.out) if args.out else default_recovered_path(src)
    report = recover(src, dst)
    state = "complete file, copied" if report.source_complete else f"writer did not finish ({report.stop_reason})"
    print(f"{src}: {state}")
    print(f"recovered {report.messages} messages from {report.chunks} complete chunks, {report.channels} "
          f"channels, {report.metadata} metadata records -> {dst}")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    """Print FILE's channels, message counts, chunks, time span and metadata names."""
    from analysis.io.recording import info

    print(info(args.file).format())
    return 0


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``recording`` with its ``recover`` and ``info`` subcommands to the ``sqkf`` parser's subparsers."""
    p = subparsers.add_parser("recording", help="salvage or summarize an MCAP recording",
                              description="Work with MCAP recordings: `recover` salvages a file whose writer "
                              "was killed, `info` summarizes channels, message counts and duration.")
    sub = p.add_subparsers(dest="recording_command", required=True, parser_class=type(p))
    r = sub.add_parser("recover", help="salvage every complete chunk of a file whose writer was killed")
    r.add_argument("file", help="the .mcap file to salvage")
    r.add_argument("--out", "-o", default=None, help="the new file (default: FILE with .recovered.mcap)")
    r.set_defaults(func=cmd_recover)
    i = sub.add_parser("info", help="channels, message counts, chunks and duration of a recording")
    i.add_argument("file", help="the .mcap file")
    i.set_defaults(func=cmd_info)
    return p


def main(argv: list[str] | None = None) -> int:
    """``python -m analysis.recording_cli recover|info FILE``: the same as ``sqkf recording ...``."""
    from analysis.subcommand import run_standalone

    return run_standalone("recording", register, argv)


if __name__ == "__main__":
    sys.exit(main())
