"""Sensor and radio faults of an episode: scheduled ones and random ones.

The thesis (Section 4.2) separates permanent failures (a camera stuck at one
angle) from intermittent ones (a short lighting change that hides a colour):
here a ``stuck-pan`` fault holds a sensor head at one pan angle, ``blind``
hides everything from a sensor for a while, ``dead-sensor`` ends a sensor for
good, ``mute`` loses every message a robot sends, and ``colour-blind`` hides
from a sensor every target whose marker has one colour (scheduled only: a
random fault would need a colour). A fault names one
sensor of its robot or, without a sensor, strikes all of them (``mute``
concerns the robot's radio and takes no sensor).

Scheduled faults (:class:`~formation_env.world.fault_config.Fault`) switch on and
off at their times; random ones (:class:`~formation_env.world.fault_config.RandomFaults`)
strike each robot's *active* sensor with probability ``1 - exp(-rate * dt)``
per step and kind. Random ``blind`` faults last ``blind_duration`` seconds,
every other random fault is permanent. Each step draws exactly
``N * len(FAULT_KINDS)`` uniforms when random faults are configured (none
otherwise), so the random stream does not depend on the state.

Example:
    >>> import numpy as np
    >>> from formation_env.world.fault_config import Fault
    >>> state = FaultState(
    ...     ["a", "b"], [["head"], ["head"]], [Fault("blind", "b", start=1.0, duration=2.0)],
    ...     None, np.random.default_rng(0), 0.1,
    ... )
    >>> state.step(1.5, np.zeros(2), np.zeros(2, dtype=int))
    >>> state.working(np.zeros(2, dtype=int)).tolist()
    [True, False]
    >>> state.active_faults()
    [('b', 'blind', None)]
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from formation_env.errors import ScenarioError
from formation_env.world.fault_config import FAULT_KINDS, Fault, RandomFaults

__all__ = ["FaultState"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]

_STUCK = FAULT_KINDS.index("stuck-pan")
_BLIND = FAULT_KINDS.index("blind")
_DEAD = FAULT_KINDS.index("dead-sensor")
_MUTE = FAULT_KINDS.index("mute")


class FaultState:
    """Which sensors and radios are faulty, step by step.

    Args:
        names: Robot names in id order.
        sensor_names: Per robot, the names of its sensors in order (the index
            of a sensor is its position here).
        faults: Scheduled faults.
        random: Rates of random faults, or ``None`` for none.
        rng: Source of all randomness.
        dt: Step length in seconds (> 0).
        markers: The marker colour of each robot in id order
            (:func:`~formation_env.envs.options.team_markers`); ``None``:
            each robot's own name.

    Raises:
        ScenarioError: A fault names an unknown robot (``faults[k].robot``),
            sensor (``faults[k].sensor``) or marker colour
            (``faults[k].colour``), a ``mute`` fault names a sensor,
            ``sensor_names`` or ``markers`` does not match ``names``, or
            ``dt`` is not positive.
    """

    def __init__(
        self,
        names: Sequence[str],
        sensor_names: Sequence[Sequence[str]],
        faults: Sequence[Fault],
        random: RandomFaults | None,
        rng: np.random.Generator,
        dt: float,
        markers: Sequence[str] | None = None,
    ) -> None:
        if isinstance(dt, bool) or not isinstance(dt, int | float) or not (0 < dt < math.inf):
            raise ScenarioError("dt", f"expected a positive finite step in seconds, got {dt!r}")
        if len(set(names)) != len(names):
            raise ScenarioError("names", f"robot names must be unique, got {list(names)}")
        if len(sensor_names) != len(names):
            raise ScenarioError(
                "sensor_names",
                f"expected {len(names)} lists of sensor names, got {len(sensor_names)}",
            )
        self.names: tuple[str, ...] = tuple(names)
        self.sensor_names: tuple[tuple[str, ...], ...] = tuple(tuple(s) for s in sensor_names)
        self.dt = float(dt)
        self.markers: tuple[str, ...] = self.names if markers is None else tuple(markers)
        if len(self.markers) != len(self.names):
            raise ScenarioError(
                "markers", f"expected {len(self.names)} marker colours, got {len(self.markers)}"
            )
        self._rng = rng
        n = len(self.names)
        k = max([1, *(len(s) for s in self.sensor_names)])
        self._valid = np.zeros((n, k), dtype=np.bool_)
        for i, sensors in enumerate(self.sensor_names):
            self._valid[i, : len(sensors)] = True
        self._rows = np.arange(n)
        self._ragged = not self._valid.all()  # some robot has fewer sensors than another
        self._faults: tuple[Fault, ...] = tuple(faults)
        self._targets = [self._resolve(j, fault) for j, fault in enumerate(self._faults)]
        # Per colour-blind fault, the targets whose marker it hides (others: None).
        self._hidden = [self._colour_targets(j, fault) for j, fault in enumerate(self._faults)]
        self._colour = any(h is not None for h in self._hidden)
        # Per robot, sensor and target: the target is hidden from that sensor by colour.
        self._colour_blind = np.zeros((n, k, n), dtype=np.bool_)
        self._was_active = np.zeros(len(self._faults), dtype=np.bool_)
        self._onset_pan: list[FloatArray] = [np.full(k, np.nan) for _ in self._faults]
        self._random = random
        self._blind_duration = 0.0 if random is None else random.blind_duration
        rates = np.zeros(len(FAULT_KINDS))
        if random is not None:
            for kind, rate in random.rates.items():
                rates[FAULT_KINDS.index(kind)] = rate
        self._strike = -np.expm1(-rates * self.dt)  # probability per robot, kind and step
        self._time = -math.inf
        self._last_pan = np.zeros((n, k))
        self._active = np.zeros(n, dtype=np.intp)
        # Random faults, per robot and sensor: stuck angle (NaN: free), blind until, dead.
        self._random_stuck = np.full((n, k), np.nan)
        self._random_blind_until = np.full((n, k), -math.inf)
        self._random_dead = np.zeros((n, k), dtype=np.bool_)
        self._random_mute = np.zeros(n, dtype=np.bool_)
        # The current state, recomputed by step().
        self._stuck = np.full((n, k), np.nan)
        self._blind = np.zeros((n, k), dtype=np.bool_)
        self._dead = np.zeros((n, k), dtype=np.bool_)
        self._mute = np.zeros(n, dtype=np.bool_)
        self._ok = self._valid.copy()  # exists, not dead, not blind

    def _resolve(self, j: int, fault: Fault) -> tuple[int, slice]:
        """Robot index and sensor columns of scheduled fault ``j``."""
        if fault.robot not in self.names:
            raise ScenarioError(
                f"faults[{j}].robot",
                f"no robot is called {fault.robot!r}; robots are {list(self.names)}",
            )
        i = self.names.index(fault.robot)
        sensors = self.sensor_names[i]
        if fault.sensor is None:
            return i, slice(0, len(sensors))
        if fault.kind == "mute":
            raise ScenarioError(
                f"faults[{j}].sensor", "a mute fault silences the robot's radio, not a sensor"
            )
        if fault.sensor not in sensors:
            raise ScenarioError(
                f"faults[{j}].sensor",
                f"robot {fault.robot} has no sensor {fault.sensor!r}; its sensors are "
                f"{list(sensors)}",
            )
        column = sensors.index(fault.sensor)
        return i, slice(column, column + 1)

    def _colour_targets(self, j: int, fault: Fault) -> BoolArray | None:
        """Targets whose marker colour-blind fault ``j`` hides (``None``: another kind)."""
        if fault.kind != "colour-blind":
            return None
        if fault.colour not in self.markers:
            raise ScenarioError(
                f"faults[{j}].colour",
                f"no robot carries a {fault.colour!r} marker; colours are "
                f"{sorted(set(self.markers))}",
            )
        return np.array([m == fault.colour for m in self.markers], dtype=np.bool_)

    @property
    def time(self) -> float:
        """Time of the last :meth:`step`, s (``-inf`` before the first)."""
        return self._time

    def _sensor_index(self, active_sensor: object) -> IntArray:
        array = np.asarray(active_sensor)
        n = len(self.names)
        if array.shape != (n,) or array.dtype.kind not in "iu":
            raise ScenarioError(
                "active_sensor", f"expected {n} integer sensor indices, got {active_sensor!r}"
            )
        index = array.astype(np.intp, copy=False)
        if n and (
            index.min() < -1
            or index.max() >= self._valid.shape[1]
            or (self._ragged and not (self._valid[self._rows, index] | (index < 0)).all())
        ):
            raise ScenarioError(
                "active_sensor",
                f"expected -1 or the index of one of the robot's sensors, got {index.tolist()}",
            )
        return index

    def step(self, time: float, pans: FloatArray, active_sensor: IntArray) -> None:
        """Advance to ``time`` seconds: switch scheduled faults, draw random ones.

        Args:
            time: Time of this step, s (normally ``step_index * dt``).
            pans: Current pan of each robot's active sensor, shape (N,), rad;
                a pan fault without an angle sticks where its sensor was last
                given here (0 for a sensor never active yet).
            active_sensor: Index of each robot's active sensor, shape (N,)
                (``-1``: none).

        Raises:
            ScenarioError: ``pans`` or ``active_sensor`` has the wrong shape or
                an out-of-range index.
        """
        n = len(self.names)
        active = self._sensor_index(active_sensor)
        pan = np.asarray(pans, dtype=np.float64)
        if pan.shape != (n,):
            raise ScenarioError("pans", f"expected an array of shape ({n},), got {pan.shape}")
        self._time = float(time)
        self._active = active
        rows = self._rows[active >= 0]
        self._last_pan[rows, active[rows]] = pan[rows]
        if self._random is None and not self._faults:
            return  # nothing can ever go wrong: the all-clear state stands

        if self._random is not None:
            self._strike_random(time, rows, active[rows])
        self._stuck[:] = self._random_stuck
        np.less(time, self._random_blind_until, out=self._blind)
        self._dead[:] = self._random_dead
        self._mute[:] = self._random_mute
        if self._colour:
            self._colour_blind[:] = False
        # In reverse, so that where stuck faults overlap the first listed one holds
        # the pan; scheduled ones overrule random ones.
        for j in range(len(self._faults) - 1, -1, -1):
            fault = self._faults[j]
            if not fault.active(time):
                self._was_active[j] = False
                continue
            i, columns = self._targets[j]
            if fault.kind == "mute":
                self._mute[i] = True
            elif fault.kind == "blind":
                self._blind[i, columns] = True
            elif fault.kind == "dead-sensor":
                self._dead[i, columns] = True
            elif fault.kind == "colour-blind":
                hidden = self._hidden[j]
                assert hidden is not None  # set for every colour-blind fault
                self._colour_blind[i, columns] |= hidden
            else:
                if not self._was_active[j]:
                    onset = self._onset_pan[j]
                    if fault.angle_deg is None:
                        onset[columns] = self._last_pan[i, columns]
                    else:
                        onset[columns] = math.radians(fault.angle_deg)
                self._stuck[i, columns] = self._onset_pan[j][columns]
            self._was_active[j] = True
        self._ok = self._valid & ~(self._dead | self._blind)

    def _strike_random(self, time: float, rows: IntArray, sensors: IntArray) -> None:
        """Draw this step's random faults on each robot's active sensor."""
        n = len(self.names)
        hits = self._rng.random((n, len(FAULT_KINDS))) < self._strike
        if not hits.any():
            return
        hit = hits[rows]
        stuck = rows[hit[:, _STUCK]]
        cells = (stuck, sensors[hit[:, _STUCK]])
        free = np.isnan(self._random_stuck[cells])
        self._random_stuck[cells[0][free], cells[1][free]] = self._last_pan[cells][free]
        blind = (rows[hit[:, _BLIND]], sensors[hit[:, _BLIND]])
        self._random_blind_until[blind] = np.maximum(
            self._random_blind_until[blind], time + self._blind_duration
        )
        self._random_dead[rows[hit[:, _DEAD]], sensors[hit[:, _DEAD]]] = True
        self._random_mute |= hits[:, _MUTE]

    def working(
        self, active_sensor: IntArray | None = None, targets: IntArray | None = None
    ) -> BoolArray:
        """Whether each robot's active sensor works (exists, not dead, not blind), shape (N,).

        Args:
            active_sensor: Sensor index per robot (``-1``: none, never
                working); ``None`` for the ones given to the last :meth:`step`.
            targets: Each robot's target id (``-1``: none); given, a sensor
                also does not work on a target whose marker colour it is
                blind to.
        """
        active = self._active if active_sensor is None else self._sensor_index(active_sensor)
        sensor = np.maximum(active, 0)
        result: BoolArray = self._ok[self._rows, sensor] & (active >= 0)
        if self._colour and targets is not None:
            target = np.asarray(targets, dtype=np.intp)
            hidden = self._colour_blind[self._rows, sensor, np.maximum(target, 0)] & (target >= 0)
            result &= ~hidden
        return result

    def stuck_pan(self, active_sensor: IntArray | None = None) -> FloatArray:
        """Pan each robot's active sensor is stuck at, rad, shape (N,); NaN where it is free.

        Args:
            active_sensor: Sensor index per robot (``-1``: none, NaN);
                ``None`` for the ones given to the last :meth:`step`.
        """
        active = self._active if active_sensor is None else self._sensor_index(active_sensor)
        result: FloatArray = self._stuck[self._rows, np.maximum(active, 0)]
        result[active < 0] = np.nan
        return result

    def muted(self) -> BoolArray:
        """Whether each robot's messages are lost, shape (N,)."""
        return self._mute.copy()

    def active_faults(self) -> list[tuple[str, str, str | None]]:
        """Faults in effect at the last step: ``(robot, kind, sensor or None)``.

        Scheduled faults come first in their order, with the sensor they name;
        random faults follow by robot, sensor and kind, each with the sensor
        it struck (``None`` for ``mute``).
        """
        found: list[tuple[str, str, str | None]] = [
            (fault.robot, fault.kind, fault.sensor)
            for j, fault in enumerate(self._faults)
            if self._was_active[j]
        ]
        blind = self._time < self._random_blind_until
        stuck = ~np.isnan(self._random_stuck)
        for i, name in enumerate(self.names):
            for k, sensor in enumerate(self.sensor_names[i]):
                for kind, flags in (("stuck-pan", stuck), ("blind", blind)):
                    if flags[i, k]:
                        found.append((name, kind, sensor))
                if self._random_dead[i, k]:
                    found.append((name, "dead-sensor", sensor))
            if self._random_mute[i]:
                found.append((name, "mute", None))
        return found
