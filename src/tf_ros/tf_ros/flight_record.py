"""A flight as a stream of node-suite messages, turned into the core's log arrays.

:class:`FlightRecord` takes the messages of ``/tf/state``, ``/tf/command``,
``/tf/controller/diagnostics``, ``/tf/flight_status`` and ``/tf/reference`` one by one, whether they
arrive live (the ``tf-fly`` monitor's callbacks) or are read back from a bag (``tf-bag report``), and
pairs them by stamp into the columns of :meth:`tf_core.simulation.FlightLog.arrays`, so that every
flight is scored by :func:`tf_core.metrics.flight_metrics` with the same code.

A message that cannot be used is never used and is counted in :attr:`FlightRecord.errors` (by kind in
:attr:`FlightRecord.rejected`): undecodable bytes, a bad state or command, a command outside the
aircraft's envelope, a second different reference, and a state stamped after the sim's final status
(which the sim cannot have published).
"""

from __future__ import annotations

import numpy as np

from tf_core.errors import TfCoreError
from tf_core.events import NORMAL_ENDS, Unfinished
from tf_core.interface import (
    TOPIC_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_FLIGHT_STATUS,
    TOPIC_REFERENCE,
    TOPIC_STATE,
)
from tf_core.parameters import TimeMode
from tf_core.reference import ReferenceTable
from tf_core.units import m_to_ft
from tf_ros.guards import CommandEnvelope, same_reference
from tf_ros.messages import (
    command_from_msg,
    level_of,
    reference_from_msg,
    state_from_msg,
    time_ns,
    values_dict,
)

TOPICS = (TOPIC_STATE, TOPIC_COMMAND, TOPIC_DIAGNOSTICS, TOPIC_FLIGHT_STATUS, TOPIC_REFERENCE)
"""The topics a flight consists of."""


class FlightRecord:
    """Collects one flight's messages (see the module docstring); callers only :meth:`add` messages."""

    def __init__(self, envelope: CommandEnvelope | None = None) -> None:
        self.envelope = envelope
        self.rejected: dict[str, int] = {}
        self.states: dict[int, tuple[float, float, float, float]] = {}
        self.commands: dict[int, tuple[float, float]] = {}
        self.diagnostics: dict[int, dict[str, str]] = {}
        self.statuses: list[dict[str, str]] = []
        self.reference: ReferenceTable | None = None
        self.final: dict[str, str] | None = None
        self.errors: list[str] = []
        self._screened = False

    def reject(self, topic: str, kind: str, why) -> None:
        """Count a message that is not used (kind e.g. malformed, out_of_envelope, second_reference)."""
        key = f"{topic.strip('/').replace('/', '_')}_{kind}"
        self.rejected[key] = self.rejected.get(key, 0) + 1
        self.errors.append(f"{topic}: {kind}: {why}")

    def add(self, topic: str, msg) -> None:
        """Take one message of one of :data:`TOPICS`; a message that cannot be used is kept in ``errors``."""
        handler = {
            TOPIC_STATE: self.add_state,
            TOPIC_COMMAND: self.add_command,
            TOPIC_DIAGNOSTICS: self.add_diagnostics,
            TOPIC_FLIGHT_STATUS: self.add_status,
            TOPIC_REFERENCE: self.add_reference,
        }.get(topic)
        if handler is not None:
            handler(msg)

    def add_state(self, msg) -> None:
        try:
            ns, s = state_from_msg(msg)
        except TfCoreError as exc:  # a bad state is counted here, never used
            self.reject(TOPIC_STATE, getattr(exc, "kind", "malformed"), exc)
            return
        if ns in self.states:
            return  # a repeated delivery
        self.states[ns] = (s.X, s.h, s.V, s.gamma)
        self._screened = False

    def add_command(self, msg) -> None:
        try:
            ns, c = command_from_msg(msg)
            if self.envelope is not None:
                self.envelope.check(c.eta, c.alpha_rad)
        except TfCoreError as exc:
            self.reject(TOPIC_COMMAND, getattr(exc, "kind", "out_of_envelope"), exc)
            return
        # The sim applies the first command that answers a state and ignores later ones (a restarted
        # or duplicate controller), so the record keeps the first too.
        self.commands.setdefault(ns, (c.eta, c.alpha_rad))

    def add_diagnostics(self, msg) -> None:
        if msg.status:
            self.diagnostics[time_ns(msg.header.stamp)] = values_dict(msg.status[0])

    def add_status(self, msg) -> None:
        values = {"message": msg.message, "level": str(level_of(msg)), **values_dict(msg)}
        self.statuses.append(values)
        if values.get("final") == "true" and self.final is None:
            self.final = values

    def add_reference(self, msg) -> None:
        try:
            table = reference_from_msg(msg)
        except TfCoreError as exc:
            self.reject(TOPIC_REFERENCE, "malformed", exc)
            return
        if self.reference is None:
            self.reference = table
        elif not same_reference(table, self.reference):
            self.reject(TOPIC_REFERENCE, "second_reference", "a second, different reference after the first")

    def screen(self) -> None:
        """Drop the states stamped after the sim's final status (t_s): none of them is the sim's."""
        if self._screened or self.final is None or "t_s" not in self.final:
            return
        end_ns = int(round(float(self.final["t_s"]) * 1e9))
        for ns in [ns for ns in self.states if ns > end_ns]:
            del self.states[ns]
            self.reject(TOPIC_STATE, "implausible", f"stamp {ns * 1e-9:.6f} s after the flight's end")
        self._screened = True

    # --- after the flight ------------------------------------------------------------------------------
    def expected(self) -> tuple[int, int | None] | None:
        """How many states, and (lock-step) commands answering them, the flight that the final status
        describes consists of, at least; None before the final status.

        The sim publishes the state at the start and one after each of its ``steps`` periods (a
        diverged one excepted); in lock-step each is answered by its command, the last too when the
        flight ended normally (:data:`~tf_core.events.NORMAL_ENDS`).
        """
        if self.final is None:
            return None
        steps = int(float(self.final.get("steps", 0)))
        need = steps + 1 if self.final.get("event") in NORMAL_ENDS else steps
        lockstep = self.final.get("mode", TimeMode.LOCKSTEP) == TimeMode.LOCKSTEP
        return need, need if lockstep else None

    def missing(self) -> list[str]:
        """What the record still lacks of the flight of :meth:`expected` (empty: nothing).

        A subscriber that matched a writer late still receives the writer's kept history on matching
        (:mod:`tf_ros.qos`), so what is missing while the nodes run may still be on its way.
        """
        expected = self.expected()
        if expected is None:
            return ["the final status"]
        self.screen()
        out = [] if self.reference is not None else ["the reference"]
        states, commands = expected
        if len(self.states) < states:
            out.append(f"states: {len(self.states)} of {states}")
        if commands is not None:
            answered = sum(ns in self.commands for ns in self.states)
            if answered < commands:
                out.append(f"commands answering the states: {answered} of {commands}")
        return out

    @property
    def ended(self) -> str:
        """Why the flight ended: the final status event, or "incomplete" if none was received."""
        if self.final is None:
            return Unfinished.INCOMPLETE
        return self.final.get("event", Unfinished.UNKNOWN)

    @property
    def ground_contact(self) -> dict | None:
        """First ground contact reported by the sim node ({"x_ft", "t_s", "depth_ft"}), if any."""
        for s in self.statuses:
            if "contact_x_m" in s:
                return {
                    "x_ft": m_to_ft(float(s["contact_x_m"])),
                    "t_s": float(s["contact_t_s"]),
                    "depth_ft": max(
                        m_to_ft(float(v["contact_depth_m"])) for v in self.statuses if "contact_depth_m" in v
                    ),
                }
        return None

    def arrays(self, lockstep: bool) -> dict[str, np.ndarray]:
        """The flight as ``FlightLog.arrays()`` columns, one row per state.

        Lock-step: each state with the command stamped with it (a state left unanswered, e.g. at a
        controller timeout, is dropped, as the core records a sample only with its solve). Real time:
        each state with the newest command stamped at or before it, i.e. the controller's answer to
        that state or to an earlier one (the plant may have held an older one if the controller lagged).
        """
        self.screen()
        if lockstep:
            stamps = sorted(ns for ns in self.states if ns in self.commands)
            cmds = [self.commands[ns] for ns in stamps]
        else:
            stamps = sorted(self.states)
            cstamps = np.asarray(sorted(self.commands), dtype=np.int64)
            k = np.searchsorted(cstamps, np.asarray(stamps, dtype=np.int64), side="right") - 1
            cmds = [self.commands[int(cstamps[i])] if i >= 0 else (np.nan, np.nan) for i in k]
        st = np.asarray([self.states[ns] for ns in stamps], dtype=float).reshape(-1, 4)
        cm = np.asarray(cmds, dtype=float).reshape(-1, 2)
        solved = [ns for ns in sorted(self.diagnostics) if ns in self.states]
        diag = [self.diagnostics[ns] for ns in solved]
        sat = dict(zip(solved, diag, strict=True))

        def flag(key):
            return np.asarray([sat.get(ns, {}).get(key) == "true" for ns in stamps], dtype=bool)

        # With fly-up protection (the controller's fly_up diagnostics): where its command was applied.
        fly_up = {}
        if any("fly_up" in d for d in diag):
            fly_up["fly_up"] = flag("fly_up")
            fly_up["predicted_clearance_ft"] = np.asarray(
                [m_to_ft(float(sat.get(ns, {}).get("predicted_clearance_m", "nan"))) for ns in stamps]
            )
        return {
            **fly_up,
            "X": st[:, 0],
            "t_s": np.asarray(stamps, dtype=float) * 1e-9,
            "h": st[:, 1],
            "V": st[:, 2],
            "gamma": st[:, 3],
            "eta": cm[:, 0],
            "alpha": cm[:, 1],
            "eta_saturated": flag("eta_saturated"),
            "alpha_saturated": flag("alpha_saturated"),
            "solve_X": np.asarray([self.states[ns][0] for ns in solved], dtype=float),
            "solve_iterations": np.asarray([int(d["iterations"]) for d in diag], dtype=int),
            "solve_converged": np.asarray([d["converged"] == "true" for d in diag], dtype=bool),
        }

    def solve_times_us(self) -> np.ndarray:
        """Per-solve wall time of the controller, us (from its diagnostics)."""
        return np.asarray([float(d.get("solve_time_us", "nan")) for _, d in sorted(self.diagnostics.items())])

    def last_diagnostics(self) -> dict[str, str]:
        """Values of the newest controller diagnostics (cumulative counters), or {}."""
        return self.diagnostics[max(self.diagnostics)] if self.diagnostics else {}

    def lockstep(self) -> bool:
        """Whether the flight was flown in lock-step (from the sim node's status; default True)."""
        for s in self.statuses:
            if "mode" in s:
                return s["mode"] == TimeMode.LOCKSTEP
        return True
