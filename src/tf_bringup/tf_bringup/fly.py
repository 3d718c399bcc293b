"""Launcher CLI ``tf-fly``: fly a scenario with the three nodes as separate processes.

The command line is fixed here (issue 4); the launcher itself is not part of this build yet, so
``main`` parses the arguments, says so on stderr and exits with status 2 (``EXIT_NOT_IMPLEMENTED``).
"""

from __future__ import annotations

import argparse
import sys

EXIT_NOT_IMPLEMENTED = 2
"""Exit status while the launcher is not implemented (the same status argparse uses for usage errors)."""


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``tf-fly``."""
    parser = argparse.ArgumentParser(
        prog='tf-fly',
        description='Fly a terrain-following scenario with the reference, simulation and controller '
        'nodes as separate processes, and print the tracking summary.',
    )
    parser.add_argument('--scenario', default='case1', help='scenario name under config/scenarios/')
    parser.add_argument(
        '--mode', choices=('lockstep', 'realtime'), default='lockstep', help='time mode of the run'
    )
    parser.add_argument('--rate', type=float, default=100.0, help='controller rate, Hz')
    parser.add_argument('--out', default=None, help='output directory (bag, report)')
    parser.add_argument('--json', action='store_true', help='print the summary as one JSON object')
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``tf-fly``; returns the process exit status."""
    args = build_parser().parse_args(argv)
    print(
        f'tf-fly: the launcher is not implemented in this build (scenario {args.scenario!r} not flown)',
        file=sys.stderr,
    )
    return EXIT_NOT_IMPLEMENTED


if __name__ == '__main__':
    sys.exit(main())
