"""The co-simulation bus: the only way into and out of the plant during a run.

Controllers (:class:`trackreplay.cosim.Controller`: ``name``, ``input_names``,
``output_names``, ``reset()``, ``step(t, signals)``) read named plant
outputs and write named plant inputs, all catalog channel names. The bus
exchanges them every communication interval (default 1 ms, an integer number
of plant steps) with a zero-order hold: at ``t_k`` every controller sees the
outputs at ``t_k`` (all controllers the same values, so their order does not
matter), and the inputs they return are held over ``[t_k, t_k+1)``.

Wiring is checked when the bus is built, never during a run: every plant
input must have exactly one writer (use :class:`ConstantInputs` for an
explicit value, e.g. zero brake pressure when no ESC runs), and a signal name
that the plant does not have, read or written, is a :class:`WiringError`
naming the closest valid names.

The loop API (FMPy-style, driven by ``replay``)::

    bus = Bus(plant, [driver, esc], communication_interval_s=0.001)
    bus.reset(entry_speed_mps=22.22, speed_hold_until_s=2.0)
    while bus.time_s < duration_s:
        bus.step()                       # one communication interval
        record(bus.time_s, bus.outputs)  # read-only mapping of catalog names
    bus.controller_states                # {controller name: its ``states`` dict}
"""

from __future__ import annotations

import difflib
import math
from types import MappingProxyType
from typing import Iterable, Mapping

from trackreplay import catalog

from plant.errors import WiringError


class ConstantInputs:
    """A controller that writes fixed values to plant inputs.

    Its values are written once per run, at the exchange of ``reset`` (it is
    ``constant``: the bus skips it afterwards; the values are held).

    Parameters
    ----------
    values : mapping
        ``{plant input name: value}`` in SI units.
    name : str
    """

    input_names: tuple[str, ...] = ()
    constant = True

    def __init__(self, values: Mapping[str, float], name: str = "constant"):
        self.name = name
        self.output_names = tuple(values)
        self._out = {k: float(v) for k, v in values.items()}
        self.states: dict[str, float] = {}

    @classmethod
    def zero(cls, names: Iterable[str], name: str = "constant-zero") -> "ConstantInputs":
        """Explicit zero on ``names``."""
        return cls({n: 0.0 for n in names}, name=name)

    @classmethod
    def no_brakes(cls) -> "ConstantInputs":
        """Zero commanded pressure on all four wheels (a run without ESC)."""
        return cls.zero([catalog.corner("brake_pressure_command", c) for c in catalog.CORNERS], name="no-esc")

    def reset(self) -> None:
        pass

    def step(self, t: float, signals: Mapping[str, float]) -> Mapping[str, float]:
        return self._out


class Bus:
    """Couples a :class:`plant.plant.Plant` with controllers.

    Parameters
    ----------
    plant : plant.plant.Plant
    controllers : sequence of Controller
    communication_interval_s : float
        Exchange interval, s; an integer multiple of the plant step.

    Raises
    ------
    WiringError
        Unknown signal, unconnected or doubly written input, or an interval
        that is not a whole number of plant steps.
    """

    def __init__(self, plant, controllers, communication_interval_s: float = 0.001):
        self.plant = plant
        self.controllers = tuple(controllers)
        n = round(communication_interval_s / plant.dt)
        if n < 1 or abs(n * plant.dt - communication_interval_s) > 1e-9 * max(1.0, communication_interval_s):
            raise WiringError(f"communication interval {communication_interval_s} s is not a whole number of "
                              f"plant steps of {plant.dt} s")
        self.communication_interval_s = n * plant.dt
        self.steps_per_interval = n
        plant.hold_inputs_for(n)
        self._wire()
        self._signals = MappingProxyType(plant.outputs)
        self._exchanges = 0
        self.time_s = 0.0

    # ------------------------------------------------------------------ wiring

    def _wire(self) -> None:
        plant = self.plant
        outputs, inputs = set(plant.output_names), set(plant.input_names)
        names = [c.name for c in self.controllers]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise WiringError(f"two controllers are both named {dup[0]!r}; controller names must be unique")
        writer: dict[str, str] = {}
        wiring = []
        for ctrl in self.controllers:
            for sig in ctrl.input_names:
                if sig not in outputs:
                    raise WiringError(self._unknown(ctrl.name, "reads", sig, plant.output_names))
            for sig in ctrl.output_names:
                if sig not in inputs:
                    raise WiringError(self._unknown(ctrl.name, "writes", sig, plant.input_names))
                if sig in writer:
                    raise WiringError(f"plant input {sig!r} is written by both {writer[sig]!r} and {ctrl.name!r}; "
                                      "every input needs exactly one writer")
                writer[sig] = ctrl.name
            wiring.append((ctrl, tuple(ctrl.output_names)))
        missing = [n for n in plant.input_names if n not in writer]
        if missing:
            raise WiringError(f"plant input {missing[0]!r} has no writer (unconnected: {', '.join(missing)}); "
                              "connect a controller or an explicit ConstantInputs")
        self._wiring = tuple(wiring)
        # Constant controllers are exchanged at reset only (their values are held).
        self._wiring_dynamic = tuple(w for w in wiring if not getattr(w[0], "constant", False))
        self.writers = MappingProxyType(dict(writer))
        # Outputs beyond the basic motion set are refreshed every exchange only if a
        # controller reads one (or a mechanism filters the outputs: its history must be
        # complete); otherwise whenever ``outputs`` is read. A hook on the present state
        # gives the same values either way.
        from plant.plant import BASIC_OUTPUT_NAMES
        basic = set(BASIC_OUTPUT_NAMES)
        self._full_every_exchange = any(
            m.outputs_keep_history for m in getattr(plant, "mechanisms", ())) or any(
            sig not in basic for ctrl in self.controllers for sig in ctrl.input_names)
        # With no controller reading an output (a replay driven open loop), none is computed until read.
        self._basic_every_exchange = any(ctrl.input_names for ctrl, _ in self._wiring_dynamic)
        self._fresh = True

    @staticmethod
    def _unknown(ctrl: str, verb: str, sig: str, valid) -> str:
        kind = "output" if verb == "reads" else "input"
        near = difflib.get_close_matches(sig, list(valid), n=3, cutoff=0.5)
        hint = f"; closest plant {kind}s: {', '.join(near)}" if near else ""
        if sig in catalog.CHANNELS:
            why = f"{sig!r} is a catalog channel but not a plant {kind}"
        else:
            why = f"{sig!r} is not a catalog channel"
        return f"controller {ctrl!r} {verb} {why}{hint}"

    # ------------------------------------------------------------------ the loop

    def reset(self, entry_speed_mps: float = 0.0, speed_hold_until_s: float = math.inf) -> None:
        """Reset plant and controllers, then exchange once at t = 0."""
        self.plant.reset(entry_speed_mps=entry_speed_mps, speed_hold_until_s=speed_hold_until_s)
        self._fresh = True
        for ctrl in self.controllers:
            ctrl.reset()
        self._exchanges = 0
        self.time_s = 0.0
        self._exchange(self._wiring)

    def step(self) -> None:
        """Advance one communication interval with the held inputs, then exchange."""
        plant = self.plant
        for _ in range(self.steps_per_interval):
            plant.step()
        full = self._full_every_exchange
        if full or self._basic_every_exchange:
            plant.update_outputs(full)
        self._fresh = full
        self._exchanges += 1
        self.time_s = self._exchanges * self.communication_interval_s
        self._exchange(self._wiring_dynamic)

    def run(self, duration_s: float, every: int = 1, callback=None) -> None:
        """Step until ``duration_s``; call ``callback(time_s, outputs)`` every ``every`` intervals."""
        n = int(round(duration_s / self.communication_interval_s))
        for k in range(1, n + 1):
            self.step()
            if callback is not None and k % every == 0:
                callback(self.time_s, self.outputs)

    def _exchange(self, wiring) -> None:
        t = self.time_s
        signals = self._signals
        inputs = self.plant.inputs
        for ctrl, names in wiring:
            out = ctrl.step(t, signals)
            for n in names:
                try:
                    inputs[n] = out[n]
                except KeyError:
                    raise WiringError(f"controller {ctrl.name!r} did not return its output {n!r}") from None

    def read_only(self, names) -> None:
        """Only ``names`` of :attr:`outputs` will be read (a run logging a few channels): the plant may
        leave the outputs neither they nor any controller's inputs name uncomputed (stale;
        :meth:`plant.plant.Plant.limit_outputs`)."""
        limit = getattr(self.plant, "limit_outputs", None)
        if limit is not None:
            limit(set(names).union(*(ctrl.input_names for ctrl in self.controllers)))

    # ------------------------------------------------------------------ views

    @property
    def outputs(self) -> Mapping[str, float]:
        """The plant outputs at :attr:`time_s` (read-only, updated in place)."""
        if not self._fresh:
            self.plant.update_outputs(True)
            self._fresh = True
        return self._signals

    @property
    def inputs(self) -> Mapping[str, float]:
        """The plant inputs held over the current interval (read-only)."""
        return MappingProxyType(self.plant.inputs)

    @property
    def controller_states(self) -> dict[str, Mapping[str, float]]:
        """``{controller name: its states dict}`` (controllers without ``states`` give ``{}``)."""
        return {c.name: getattr(c, "states", {}) for c in self.controllers}
