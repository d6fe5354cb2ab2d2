"""sensor_lag: a pure delay and a first-order lag on the measured channels.

Measurement model (outputs only)
--------------------------------
Each listed channel ``u`` is read as ``y``::

    u_d(t) = u(t - T_d)                 (transport, filter group delay, time stamps)
    tau dy/dt + y = u_d                 (the sensor's own bandwidth)

so a sine of frequency w is delayed by ``w T_d + atan(w tau)`` rad and
attenuated by ``1 / sqrt(1 + (w tau)^2)``: a phase lag that grows with
frequency but not with speed (tire relaxation's lag falls with speed).
The state is advanced at every output update over the elapsed time
``h`` with the exact zero-order-hold step ``y += (1 - exp(-h / tau)) (u_d - y)``
(``u_d`` of the previous update held over the interval, which makes a step
response exactly ``1 - exp(-t / tau)`` at the updates), the delay interpolates linearly between stored
updates (continuous in ``T_d``); before ``T_d`` has elapsed the channel
reads its value at t = 0 (the sensor was at rest). ``tau = 0`` and
``T_d = 0`` are the ideal sensor.

Parameters and typical values
-----------------------------
- ``time_constant`` 0.01 s, range 0...0.2 s: a 16 Hz first-order sensor
  bandwidth [assumed; test-grade IMUs are specified by bandwidths of tens of
  Hz, not found in the reference].
- ``delay`` 0.01 s, range 0...0.2 s: sampling, filtering and
  time-stamping of a data logger [assumed].
- ``channels``: the plant outputs it applies to; default the inertial
  sensor's (yaw, roll and pitch rate; longitudinal, lateral and vertical
  acceleration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from plant import hooks
from plant.mechanisms.common import check_output_order, effects, mparam
from trackreplay import catalog
from trackreplay.errors import ConfigError

INERTIAL = tuple(catalog.get(n).name for n in ("yaw_rate", "roll_rate", "pitch_rate", "longitudinal_acceleration",
                                                "lateral_acceleration", "vertical_acceleration"))


@dataclass(frozen=True)
class SensorLagParams:
    time_constant: float = mparam("s", 0.01, min=0.0, max=0.2, doc="first-order lag tau [assumed]")
    delay: float = mparam("s", 0.01, min=0.0, max=0.2, doc="pure delay T_d [assumed]")
    channels: tuple[str, ...] = mparam("-", INERTIAL, doc="plant outputs it applies to (catalog names)")


@hooks.register
class SensorLag(hooks.Mechanism):
    """Pure delay and first-order lag of the listed output channels."""

    name = "sensor_lag"
    kind = "measurement"
    outputs_keep_history = True   # the delay line and the lag's state advance at every update
    stage = 30
    Params = SensorLagParams
    signature = {
        "channels": effects("delay", *INERTIAL),
        "band_hz": (0.5, 20.0),
        "regime": ("transient",),
        "scales_with": ("frequency",),
        "direction": "odd",
        "main_param": "time_constant",
    }

    def attach(self, plant) -> None:
        check_output_order(plant)
        p = self.params
        for name in p.channels:
            catalog.get(name)  # KeyError with the closest names
            if name not in plant.outputs:
                raise ConfigError(plant.vehicle.name, f"{name!r} is not a plant output",
                                  where="key 'sensor_lag.channels'")
        self._names = tuple(p.channels)
        m = len(self._names)
        # Enough room for one update per plant step over the delay, plus the two samples around it.
        self._n = int(math.ceil(p.delay / plant.dt)) + 3
        self._t = [0.0] * self._n
        self._u = [[0.0] * self._n for _ in range(m)]
        self._y = [0.0] * m
        self._ud = [0.0] * m  # delayed input at the previous update (held over the interval)
        self._head = 0      # ring index of the newest sample
        self._count = 0     # samples stored
        self._cursor = 0    # ring index at or just before t - T_d (moves forward only)
        self._last_t = 0.0

    def reset(self, plant) -> None:
        self._count = 0

    def outputs(self, plant, o) -> None:
        t = plant.time_s
        names, n = self._names, self._n
        if self._count == 0:  # first update of a run: steady state at the current values
            for k, name in enumerate(names):
                u = o[name]
                self._u[k][0] = u
                self._y[k] = u
                self._ud[k] = u
            self._t[0] = t
            self._head = self._cursor = 0
            self._count = 1
            self._last_t = t
            return
        h = t - self._last_t
        if h > 0.0:
            self._head = (self._head + 1) % n
            self._count = min(self._count + 1, n)
        head = self._head
        self._t[head] = t
        for k, name in enumerate(names):
            self._u[k][head] = o[name]
        i0, i1, f = self._bracket(t - self.params.delay)
        tau = self.params.time_constant
        # exact first-order step over the elapsed h (no time elapsed: no change)
        a = 1.0 if tau <= 0.0 else (1.0 - math.exp(-h / tau) if h > 0.0 else 0.0)
        for k, name in enumerate(names):
            u = self._u[k]
            y = self._y[k] + a * (self._ud[k] - self._y[k])
            self._y[k] = y
            self._ud[k] = u[i0] + f * (u[i1] - u[i0])
            o[name] = y if tau > 0.0 else self._ud[k]
        self._last_t = t

    def _bracket(self, target: float) -> tuple[int, int, float]:
        """Ring indices (i0, i1) and weight f with u(target) = u[i0] + f (u[i1] - u[i0])."""
        n, tt = self._n, self._t
        oldest = (self._head - self._count + 1) % n
        c = self._cursor
        # keep the cursor within the stored window
        if (c - oldest) % n >= self._count:
            c = oldest
        if target <= tt[oldest]:
            self._cursor = oldest
            return oldest, oldest, 0.0
        while c != self._head:
            nxt = (c + 1) % n
            if tt[nxt] > target:
                break
            c = nxt
        self._cursor = c
        if c == self._head:
            return c, c, 0.0
        nxt = (c + 1) % n
        span = tt[nxt] - tt[c]
        return c, nxt, (target - tt[c]) / span if span > 0.0 else 0.0
