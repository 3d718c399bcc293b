"""The flight events written once (:mod:`tf_core.events`): their wire text, which of them end a flight,
and no module under ``src/`` that writes one as a loose string (an AST scan, so a new literal fails).
Likewise the parameter choices (:mod:`tf_core.parameters`: Law, TimeMode, GroundContact): their text,
and no module under ``src/`` that compares with one written as a string."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest

from tf_core import events, parameters
from tf_core.events import ControllerEvent, FlightEvent, Unfinished, is_final
from tf_core.parameters import RUN, SIMULATION, GroundContact, Law, TimeMode
from tf_core.stepper import END_ORDER, end_of_flight

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
EVENTS_MODULE = SRC / "tf_core" / "tf_core" / "events.py"

# The text on /tf/flight_status, in summaries, Parquet rows and recorded bags: retyped, not imported,
# so that renaming a value (which would break every recording) fails here.
WIRE_TEXT = {
    "waiting",
    "flying",
    "stale_command",
    "compromised",
    "ground_contact",
    "x_final",
    "time_limit",
    "diverged",
    "controller_timeout",
}
FLY_UP_TEXT = {"fly_up", "fly_up_end"}
UNFINISHED_TEXT = {"aborted", "incomplete", "unknown", "interrupted", "timeout", "node_failure"}
ALL_VALUES = {e.value for enum in (FlightEvent, ControllerEvent, Unfinished) for e in enum}

EVENT_SINKS = {
    "publish_status",  # tf_sim_node.sim_node.SimNode: (event, level, message)
    "status_msg",  # tf_ros.messages: (name, event, level, message, values)
    "event_status",
    "fly_up_status",
    "publish_fly_up",
    "is_final",
    "FlyUpCommand",
}
"""Calls that take an event: none of their arguments may be an event written as a string."""
EVENT_KEYS = {"event", "ended"}
"""Keys and keywords whose value is an event."""


def test_the_wire_text_is_unchanged():
    assert {e.value for e in FlightEvent} == WIRE_TEXT
    assert {e.value for e in ControllerEvent} == FLY_UP_TEXT
    assert {e.value for e in Unfinished} == UNFINISHED_TEXT
    assert len(ALL_VALUES) == len(WIRE_TEXT) + len(FLY_UP_TEXT) + len(UNFINISHED_TEXT), "a value in two enums"
    assert {e.value for e in events.WIRE_EVENTS} == WIRE_TEXT | FLY_UP_TEXT


@pytest.mark.parametrize("event", [*FlightEvent, *ControllerEvent, *Unfinished])
def test_an_event_reads_and_serialises_as_its_text(event):
    text = event.value
    assert event == text and str(event) == text and f"{event}" == text and f"{event!r}" == repr(text)
    assert json.dumps({"event": event}) == json.dumps({"event": text})
    assert hash(event) == hash(text) and {text: 1}[event] == 1


def test_the_event_groups_partition_the_sim_events():
    status, final = set(events.STATUS_EVENTS), set(events.FINAL_EVENTS)
    assert status | final | {FlightEvent.GROUND_CONTACT} == set(FlightEvent)
    assert not status & final and FlightEvent.GROUND_CONTACT not in status | final
    assert set(events.END_EVENTS) <= final | {FlightEvent.GROUND_CONTACT}
    assert FlightEvent.CONTROLLER_TIMEOUT not in events.END_EVENTS  # the core's loops have no timeout
    assert set(events.NORMAL_ENDS) == {
        FlightEvent.X_FINAL,
        FlightEvent.TIME_LIMIT,
        FlightEvent.GROUND_CONTACT,
    }


@pytest.mark.parametrize("stop", [True, False])
def test_is_final(stop):
    expected = {
        "x_final": True,
        "time_limit": True,
        "diverged": True,
        "controller_timeout": True,
        "ground_contact": stop,
        "waiting": False,
        "flying": False,
        "stale_command": False,
        "compromised": False,
        "fly_up": False,
        "fly_up_end": False,
    }
    assert {e: is_final(e, stop) for e in expected} == expected
    # the plain text (a status read back from a topic or a bag) answers as the member does
    assert all(is_final(FlightEvent(e) if e in WIRE_TEXT else e, stop) == v for e, v in expected.items())
    assert not any(is_final(e, stop) for e in Unfinished)


def test_the_stepper_end_order_is_the_end_events():
    """END_ORDER is the order of the end rules (stepper); its events are the core's ends (events)."""
    assert {*END_ORDER, FlightEvent.DIVERGED} == set(events.END_EVENTS)
    assert len(END_ORDER) == len(set(END_ORDER)) == len(end_of_flight(True, 1.0, 1.0, 0.5, 0.0, True))
    assert all(is_final(e, True) for e in END_ORDER)
    # each mask of end_of_flight alone says its own event: contact only when stopping on it
    for touched, at_xf, late, want in (
        (True, False, False, FlightEvent.GROUND_CONTACT),
        (False, True, False, FlightEvent.X_FINAL),
        (False, False, True, FlightEvent.TIME_LIMIT),
    ):
        hits = end_of_flight(touched, 1.0 if at_xf else 0.0, 2.0 if late else 0.0, 0.5, 1.0, True)
        assert [e for e, hit in zip(END_ORDER, hits, strict=True) if hit] == [want]


# --- no loose event strings under src/ -------------------------------------------------------------------


def _call_name(call: ast.Call) -> str | None:
    f = call.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None


def _is_event_const(node) -> bool:
    return isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in ALL_VALUES


def _branches(node):
    """The values an expression can take: through ``a if c else b`` and ``a or b``."""
    if isinstance(node, ast.IfExp):
        yield from _branches(node.body)
        yield from _branches(node.orelse)
    elif isinstance(node, ast.BoolOp):
        for v in node.values:
            yield from _branches(v)
    else:
        yield node


def _scan_compare(node: ast.Compare, flag, is_const, found: set) -> None:
    """A comparison's constants: both sides of ``==``/``!=``/``is`` go to ``flag`` (which follows
    ``a if c else b`` and ``a or b``), the literal elements of ``in (...)`` straight into ``found``."""
    operands = [node.left, *node.comparators]
    for op, left, right in zip(node.ops, operands[:-1], operands[1:], strict=True):
        if isinstance(op, ast.Eq | ast.NotEq | ast.Is | ast.IsNot):
            flag(left)
            flag(right)
        elif isinstance(op, ast.In | ast.NotIn) and isinstance(right, ast.Tuple | ast.List | ast.Set):
            found.update((e.lineno, e.col_offset, e.value) for e in right.elts if is_const(e))


def _event_set(node) -> bool:
    """A tuple, list or set literal of event strings only (a set of events, not a list of columns)."""
    return (
        isinstance(node, ast.Tuple | ast.List | ast.Set)
        and bool(node.elts)
        and all(_is_event_const(e) for e in node.elts)
    )


def loose_events(source: str) -> list[tuple[int, str]]:
    """(line, text) of every event written as a string literal where an event goes: compared with
    ``==``/``!=``/``in (...)``, assigned, returned, a default, a dict value, the value of an ``event`` /
    ``ended`` key or keyword, an argument of a call that takes an event, or a set of them."""
    found: set[tuple[int, int, str]] = set()

    def flag(node) -> None:
        for v in _branches(node):
            if _is_event_const(v):
                found.add((v.lineno, v.col_offset, v.value))
            elif _event_set(v):
                found.update((e.lineno, e.col_offset, e.value) for e in v.elts)

    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Compare):
            _scan_compare(node, flag, _is_event_const, found)
        elif isinstance(node, ast.Assign | ast.AnnAssign | ast.AugAssign | ast.NamedExpr | ast.Return):
            if node.value is not None:
                flag(node.value)
        elif isinstance(node, ast.Yield | ast.Lambda):
            flag(node.value if isinstance(node, ast.Yield) else node.body)
        elif isinstance(node, ast.arguments):
            for d in [*node.defaults, *node.kw_defaults]:
                if d is not None:
                    flag(d)
        elif isinstance(node, ast.Dict):
            for v in node.values:
                flag(v)
        elif isinstance(node, ast.Call):
            name = _call_name(node)
            if name in EVENT_SINKS:
                for a in node.args:
                    flag(a)
            if node.args and isinstance(node.args[0], ast.Constant) and node.args[0].value in EVENT_KEYS:
                for a in node.args[1:]:
                    flag(a)  # mapping.get("event", "unknown")
            for kw in node.keywords:
                if name in EVENT_SINKS or kw.arg in EVENT_KEYS:
                    flag(kw.value)
    return [(line, text) for line, _, text in sorted(found)]


def _sources():
    files = sorted(p for p in SRC.rglob("*.py") if "test" not in p.relative_to(SRC).parts[1:-1])
    return [p for p in files if p != EVENTS_MODULE and ".egg-info" not in str(p)]


def test_the_scan_finds_loose_events():
    """The scanner itself: every way of writing an event as a string is found; keys and columns are not."""
    loose = """
def a(event="x_final"):
    if event == "ground_contact" or event in ("diverged", "time_limit"):
        return "flying"
    ended = "aborted" if event else "node_failure"
    node.publish_status("stale_command", 1, "m")
    status_msg(f"{name}/flight", "fly_up", 0, f"fly-up at {x}", {})
    FINAL = ["x_final", "controller_timeout"]
    out = {"event": "fly_up_end", "ended": x}
    make(event="compromised")
    return final.get("event", "unknown")
"""
    found = loose_events(loose)
    assert [t for _, t in found] == [
        "x_final",
        "ground_contact",
        "diverged",
        "time_limit",
        "flying",
        "aborted",
        "node_failure",
        "stale_command",
        "fly_up",
        "x_final",
        "controller_timeout",
        "fly_up_end",
        "compromised",
        "unknown",
    ]
    keys_and_columns = """
p["ground_contact"] == "stop"
out["ground_contact"] = contact is not None
summary = {"compromised": alarms, "fly_up": flags}
columns = ("t_s", "fly_up", "predicted_clearance_ft")
if "fly_up" in arrays and p["fly_up"]:
    ParamSpec("fly_up", True, "fly-up protection")
getattr(args, "fly_up", "on")
print(f"waiting for {topic}")
"""
    assert loose_events(keys_and_columns) == []


def test_no_module_writes_an_event_as_a_string():
    """Every event the nodes publish, the core returns and the summaries and reports carry comes from
    :mod:`tf_core.events`; a string literal equal to one where an event goes fails here."""
    sources = _sources()
    scanned = {p.relative_to(SRC).parts[0] for p in sources}
    assert {"tf_core", "tf_sim_node", "tf_controller_node", "tf_bringup", "tf_ros", "tf_bag"} <= scanned
    offenders = [
        f"{p.relative_to(ROOT)}:{line}: {text!r}"
        for p in sources
        for line, text in loose_events(p.read_text(encoding="utf-8"))
    ]
    assert not offenders, "events written as strings (use tf_core.events):\n" + "\n".join(offenders)


def test_the_nodes_publish_events_of_the_enums_only():
    """The event argument of every status the sim and controller nodes publish is a member of an enum of
    tf_core.events (``Ev.X``) or a variable that carries one (the stepper's or the fly-up monitor's)."""
    checked = 0
    for pkg in ("tf_sim_node", "tf_controller_node"):
        for path in sorted((SRC / pkg / pkg).glob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            aliases = {
                a.asname or a.name: a.name
                for n in ast.walk(tree)
                if isinstance(n, ast.ImportFrom) and n.module == "tf_core.events"
                for a in n.names
            }
            for node in ast.walk(tree):
                if not isinstance(node, ast.Call) or _call_name(node) not in ("publish_status", "status_msg"):
                    continue
                arg = node.args[0 if _call_name(node) == "publish_status" else 1]
                where = f"{path.relative_to(ROOT)}:{node.lineno}"
                if isinstance(arg, ast.Attribute):
                    assert isinstance(arg.value, ast.Name) and arg.value.id in aliases, where
                    enum = getattr(events, aliases[arg.value.id])
                    assert enum in (FlightEvent, ControllerEvent) and arg.attr in enum.__members__, where
                else:
                    assert isinstance(arg, ast.Name) and arg.id == "event", where
                checked += 1
    assert checked >= 10  # the sim node's waiting, flying, ... and the controller's fly-up


# --- the parameter choices (tf_core.parameters): no comparison with a loose string under src/ -------------

PARAMETERS_MODULE = SRC / "tf_core" / "tf_core" / "parameters.py"
# The text in YAML, on the ROS parameters and in argparse: retyped, not imported (as WIRE_TEXT above).
CHOICE_TEXT = {
    "Law": ("predictive", "nmpc"),
    "TimeMode": ("lockstep", "realtime"),
    "GroundContact": ("stop", "continue"),
}
CHOICE_VALUES = {v for values in CHOICE_TEXT.values() for v in values}


def test_the_choice_text_is_unchanged():
    for enum in (Law, TimeMode, GroundContact):
        assert tuple(m.value for m in enum) == CHOICE_TEXT[enum.__name__]
    # the tuples every reader (Field.choices, argparse, tf_core.scenarios) uses are the plain values
    for name, enum in (("LAWS", Law), ("TIME_MODES", TimeMode), ("GROUND_CONTACT_MODES", GroundContact)):
        tup = getattr(parameters, name)
        assert tup == CHOICE_TEXT[enum.__name__] and all(type(v) is str for v in tup)
    assert RUN["law"].choices == parameters.LAWS and RUN["mode"].choices == parameters.TIME_MODES
    assert SIMULATION["ground_contact"].choices == parameters.GROUND_CONTACT_MODES
    assert [parameters.ground_contact_mode(s) for s in (True, False)] == ["stop", "continue"]
    assert all(type(parameters.ground_contact_mode(s)) is str for s in (True, False))


@pytest.mark.parametrize("member", [*Law, *TimeMode, *GroundContact])
def test_a_choice_reads_and_serialises_as_its_text(member):
    text = member.value
    assert member == text and str(member) == text and f"{member}" == text and f"{member!r}" == repr(text)
    assert json.dumps({"law": member}) == json.dumps({"law": text}) and hash(member) == hash(text)


def _is_choice_const(node) -> bool:
    return isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in CHOICE_VALUES


def loose_choices(source: str) -> list[tuple[int, str]]:
    """(line, text) of every choice value written as a string literal in a comparison (``==``, ``!=``,
    ``is``, ``in (...)``, through ``a if c else b`` / ``a or b``) or chosen between as
    ``"a" if c else "b"``."""
    found: set[tuple[int, int, str]] = set()

    def flag(node) -> None:
        found.update((v.lineno, v.col_offset, v.value) for v in _branches(node) if _is_choice_const(v))

    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Compare):
            _scan_compare(node, flag, _is_choice_const, found)
        elif isinstance(node, ast.IfExp) and _is_choice_const(node.body) and _is_choice_const(node.orelse):
            flag(node)
    return [(line, text) for line, _, text in sorted(found)]


def test_the_scan_finds_loose_choices():
    loose = """
if law == "nmpc" or spec.law != "predictive":
    lockstep = args.mode == "lockstep"
stop = p["ground_contact"] in ("stop",)
mode = "realtime" if fast else "lockstep"
gc = "stop" if stop else "continue"
ok = "nmpc" is law
"""
    assert [t for _, t in loose_choices(loose)] == [
        "nmpc",
        "predictive",
        "lockstep",
        "stop",
        "realtime",
        "lockstep",
        "stop",
        "continue",
        "nmpc",
    ]
    keys_and_names = """
n = sec.section("nmpc", {})
if "nmpc" in run.metrics and sec.has("nmpc"):
    entry["nmpc"] = run.metrics["nmpc"]
solver = casadi.nlpsol("nmpc", plugin, nlp, opts)
raise sec.error("nmpc", "only with law: nmpc")
"""
    assert loose_choices(keys_and_names) == []


def test_no_module_compares_with_a_choice_as_a_string():
    """Every comparison with a law, a time mode or a ground-contact mode uses the members of
    tf_core.parameters (Law, TimeMode, GroundContact); a string literal equal to one fails here."""
    sources = [p for p in _sources() if p != PARAMETERS_MODULE]
    offenders = [
        f"{p.relative_to(ROOT)}:{line}: {text!r}"
        for p in sources
        for line, text in loose_choices(p.read_text(encoding="utf-8"))
    ]
    assert not offenders, "choices compared as strings (use tf_core.parameters):\n" + "\n".join(offenders)
