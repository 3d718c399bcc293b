"""``tf-bag``: info, reindex, record and play rosbag2 MCAP bags.

Subcommands live in :data:`SUBCOMMANDS` (name -> (add_arguments, run)); a new one (e.g.
``report``) registers itself there with :func:`register`.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable
from pathlib import Path

from tf_bag.errors import BagDamageWarning, BagError

MAX_SECONDS = 10 * 365 * 86_400.0
"""Longest --duration and --start-offset, s (ten years: beyond any bag, and within int64 ns)."""
AddArgs = Callable[[argparse.ArgumentParser], None]
Run = Callable[[argparse.Namespace], int]
SUBCOMMANDS: dict[str, tuple[str, AddArgs, Run]] = {}


def register(name: str, help_text: str, add_arguments: AddArgs, run: Run) -> None:
    """Add a subcommand to ``tf-bag``."""
    SUBCOMMANDS[name] = (help_text, add_arguments, run)


# -- info ---------------------------------------------------------------------------------------
def _info_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", type=Path, help="bag directory or .mcap file")


def _info(args: argparse.Namespace) -> int:
    from tf_bag.info import format_info

    print(format_info(args.bag))
    return 0


# -- reindex ------------------------------------------------------------------------------------
def _reindex_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", type=Path, help="bag directory")


def _reindex(args: argparse.Namespace) -> int:
    from tf_bag.reindex import reindex

    meta, damage = reindex(args.bag)  # each damage is also a BagDamageWarning, printed by main()
    skipped = [d for d in damage if "chunk skipped" in d.reason]
    print(
        f"{args.bag / 'metadata.yaml'}: {meta.message_count} messages on {len(meta.topics)} topics"
        + (f" ({len(skipped)} damaged chunk(s) skipped)" if skipped else "")
    )
    # A cut tail (a killed recorder) is what reindex is for; a damaged chunk inside the file is not.
    return 1 if skipped else 0


# -- record / play share the ROS set-up ---------------------------------------------------------
def _spin_until(node, done: Callable[[], bool], stop: threading.Event) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok() and not stop.is_set() and not done():
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.remove_node(node)


def _install_stop(stop: threading.Event) -> None:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())


def _record_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, help="bag directory to create (must not exist)")
    p.add_argument("--topics", nargs="+", default=[], help="topics to record")
    p.add_argument("--all", action="store_true", help="record every topic that appears")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")


def _record(args: argparse.Namespace) -> int:
    if not args.topics and not args.all:
        raise BagError("record: give --topics or --all")
    if args.duration is not None and not (math.isfinite(args.duration) and 0 < args.duration <= MAX_SECONDS):
        raise BagError(f"record: --duration {args.duration!r}: allowed range (0, {MAX_SECONDS:g}] s")
    from tf_bag.player import check_topic_name

    for name in args.topics:
        check_topic_name(name, "record: --topics")
    import rclpy

    from tf_bag.recorder import Recorder
    from tf_bag.writer import Writer
    from tf_ros.realtime import yield_to_loops
    from tf_ros.runner import register_stacks_signal
    from tf_ros.transport import use_observer_transport

    stop = threading.Event()
    writer = Writer(args.out)
    # A recorder is an observer: UDP unless a transport is chosen (tf_ros.transport: a SIGKILLed
    # shared-memory reader can freeze the nodes that publish to it).
    use_observer_transport()
    yield_to_loops("tf-bag record")  # and it yields the cores to the loops (tf_ros.realtime.OBSERVER_NICE)
    register_stacks_signal()  # (tf-fly asks for the stacks before a SIGKILL)
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    _install_stop(stop)
    node = None
    writer.open()
    try:
        node = Recorder(writer, args.topics, all_topics=args.all)
        deadline = None if args.duration is None else time.monotonic() + args.duration
        _spin_until(node, lambda: deadline is not None and time.monotonic() >= deadline, stop)
        node.poll(final=True)
        print(f"{args.out}: recorded {node.received} messages on {len(node.recorded_topics)} topics")
    finally:
        if node is not None:
            node.destroy_node()
        writer.close()
        rclpy.try_shutdown()
    return 0


def _play_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", type=Path, help="bag directory or .mcap file")
    p.add_argument("--rate", type=float, default=1.0, help="speed factor (default 1.0)")
    p.add_argument("--start-offset", type=float, default=0.0, help="skip the first S seconds")
    p.add_argument("--topics", nargs="+", default=None, help="only these topics")
    p.add_argument("--remap", nargs="+", default=[], metavar="FROM:=TO", help="rename topics")
    p.add_argument("--loop", action="store_true", help="play again at the end (stop with Ctrl-C)")
    p.add_argument(
        "--clock",
        nargs="?",
        type=float,
        const=100.0,
        default=None,
        metavar="HZ",
        help="publish /clock from the bag time (default 100 Hz)",
    )
    p.add_argument(
        "--services",
        nargs="+",
        default=None,
        metavar="SERVICE",
        help="only these services' recorded events (default all, as ros2 bag play)",
    )
    p.add_argument(
        "-d",
        "--delay",
        type=float,
        default=0.5,
        metavar="S",
        help="sleep before each pass, s (default 0.5, time for DDS discovery; ros2 bag play: 0)",
    )
    p.add_argument(
        "--wait-for-subscribers",
        type=int,
        default=0,
        metavar="N",
        help="before the first message, wait until every played topic has N subscribers",
    )
    p.add_argument(
        "--wait-timeout",
        type=float,
        default=60.0,
        metavar="S",
        help="give up waiting for subscribers after S seconds (default 60)",
    )


def _play(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.start_offset) and 0 <= args.start_offset <= MAX_SECONDS):
        raise BagError(f"play: --start-offset {args.start_offset!r}: allowed range [0, {MAX_SECONDS:g}] s")
    if not (math.isfinite(args.rate) and 1e-3 <= args.rate <= 1e3):
        raise BagError(f"play: --rate {args.rate!r}: allowed range [0.001, 1000]")
    if args.clock is not None and not (math.isfinite(args.clock) and 0.01 <= args.clock <= 10_000):
        raise BagError(f"play: --clock {args.clock!r}: allowed range [0.01, 10000] Hz")
    if args.topics:
        from tf_bag.player import check_topic_name

        for name in args.topics:
            check_topic_name(name, "play: --topics")
    import rclpy

    from tf_bag.player import Player, parse_remaps
    from tf_bag.reader import Reader

    remaps = parse_remaps(args.remap)
    reader = Reader(args.bag)
    reader.open()
    stop = threading.Event()
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the skipped topics are printed below, one line each
            node = Player(
                reader,
                rate=args.rate,
                start_offset_ns=int(round(args.start_offset * 1e9)),
                topics=args.topics,
                remaps=remaps,
                loop=args.loop,
                clock_hz=args.clock,
                services=args.services,
                delay_s=args.delay,
                wait_for_subscribers=args.wait_for_subscribers,
                wait_timeout_s=args.wait_timeout,
            )
        for topic, why in node.skipped.items():
            print(f"tf-bag play: warning: {topic}: {why}; not playing it", file=sys.stderr)
        _install_stop(stop)
        stop_watch = threading.Thread(target=lambda: (stop.wait(), node.stop()), daemon=True)
        stop_watch.start()
        spinner = threading.Thread(target=_spin_until, args=(node, lambda: False, stop), daemon=True)
        spinner.start()
        count = node.play()
        stop.set()
        spinner.join(timeout=1.0)
        print(f"{args.bag}: published {count} messages")
    finally:
        if node is not None:
            node.destroy_node()
        reader.close()
        rclpy.try_shutdown()
    return 0


register("info", "summarise a bag (like ros2 bag info)", _info_args, _info)
register("reindex", "rebuild metadata.yaml from the .mcap files", _reindex_args, _reindex)
register("record", "record topics into a new bag", _record_args, _record)
register("play", "publish a bag with its recorded QoS and timing", _play_args, _play)


def _report_args(p: argparse.ArgumentParser) -> None:
    from tf_bag.report import add_arguments

    add_arguments(p)


def _report(args: argparse.Namespace) -> int:
    from tf_bag.report import run

    return run(args)


register("report", "tracking metrics, timing and figures of a recorded flight", _report_args, _report)


def _regress_args(p: argparse.ArgumentParser) -> None:
    from tf_bag.regress import add_arguments

    add_arguments(p)


def _regress(args: argparse.Namespace) -> int:
    from tf_bag.regress import run

    return run(args)


register(
    "regress",
    "replay a flight's states into a fresh controller and compare its commands",
    _regress_args,
    _regress,
)


def build_parser() -> argparse.ArgumentParser:
    """The ``tf-bag`` argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(prog="tf-bag", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (help_text, add_arguments, run) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text)
        add_arguments(p)
        p.set_defaults(run=run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``tf-bag``; a :class:`BagError` prints one line and exits with status 2."""
    args = build_parser().parse_args(argv)

    def show(message, category, filename, lineno, file=None, line=None):
        # Damage the reader recovered from is news for the user, not a Python warning with a source line.
        print(f"tf-bag {args.command}: warning: {message}", file=sys.stderr)

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", BagDamageWarning)
            warnings.showwarning = show
            return args.run(args)
    except ValueError as exc:  # BagError, and the core's ConfigError/InputError (report)
        print(f"tf-bag {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. --out naming a file or a read-only directory
        where = f" {exc.filename}" if exc.filename else ""
        print(f"tf-bag {args.command}: error:{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
