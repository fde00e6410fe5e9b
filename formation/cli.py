"""The `formation` command line. Each sub-command lives in its own small function.

Exit codes: 0 success, 1 unexpected failure, 2 bad input (a message, never a traceback).
"""

from __future__ import annotations

import argparse
import sys

from formation import __version__


class UserError(Exception):
    """Bad input from the user: printed as one message, exit code 2."""


def _cmd_demo(args: argparse.Namespace) -> int:
    print(f"formation {__version__}: the world simulation arrives with the physics package.")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="formation",
        description="e-puck leader-follower formation learned with epsilon-greedy GQ(lambda).",
    )
    parser.add_argument("--version", action="version", version=f"formation {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser("demo", help="run the default demo")
    demo.set_defaults(func=_cmd_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except UserError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
