"""The plant node as a stock ros2_control chain (``interface: ros2_control``), without ROS.

What a controller outside ros2_control meets on a ROS 2 Jazzy robot, emulated from
ros2_controllers' behaviour:

- **joint_state_broadcaster** publishes ``/joint_states`` (sensor_msgs/JointState,
  SystemDefaultsQoS: reliable, keep-last 10, volatile) at every update of the controller
  manager, stamped with the update time, in its own joint order (``ros2_control.joints``),
  with position, velocity and effort arrays always full length and NaN for every state
  interface a joint does not have (``ros2_control.without_velocity``,
  ``ros2_control.without_effort``: the joints without one). The effort state is the effort the
  hardware applied over the last period.
- **JointGroupEffortController** (forward_command_controller) takes
  std_msgs/Float64MultiArray on ``/<ros2_control.controller>/commands``, one value per
  joint in the model's joint order (its ``joints`` parameter), keeps the latest message and
  writes it at the next update: latest wins, and a command computed from the state of
  update k takes effect at update k+1, one full period later. A message of the wrong length
  is refused (counted, logged), the last good command kept.

In ``lockstep`` the update k+1 happens when the command answering state k has come, so the
run is exactly ``tdc sim --latency ros2_control`` (the node runs the same
:class:`~tdc_control.latency.DelayLine`). In ``realtime`` :class:`ForwardCommandDriver`
updates on the wall clock: commands arriving within a period are held until the next
update (never applied mid-period).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from tdc_control.params import ConfigError, ParamSpec
from tdc_plant_sim.drivers import NOTHING, Action, RealtimeDriver

INTERFACES = ('tdc', 'ros2_control')

ROS2_CONTROL_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('interface', 'tdc', 'string',
              "tdc: this package's topics (joint_states, effort_commands; command_type); "
              'ros2_control: a stock ros2_control chain, joint_state_broadcaster and '
              'JointGroupEffortController (ros2_control.*): one period of delay, NaN for the '
              'interfaces a joint does not have.', choices=INTERFACES, read_only=True),
    ParamSpec('ros2_control.controller', 'effort_controller', 'string',
              "ros2_control: the effort controller's name; it takes "
              'Float64MultiArray on /<name>/commands.', read_only=True),
    ParamSpec('ros2_control.joints', [], 'string_array',
              "ros2_control: joint_state_broadcaster's joint order (a permutation of the "
              "model's joints); empty: the model's.", allow_empty=True, read_only=True),
    ParamSpec('ros2_control.without_velocity', [], 'string_array',
              'ros2_control: the joints that have no velocity state interface; '
              'joint_states.velocity is NaN for them.', allow_empty=True, read_only=True),
    ParamSpec('ros2_control.without_effort', [], 'string_array',
              'ros2_control: the joints that have no effort state interface; '
              'joint_states.effort is NaN for them.', allow_empty=True, read_only=True),
)
_SPEC = {spec.name: spec for spec in ROS2_CONTROL_SPECS}


class BroadcasterLayout:
    """joint_state_broadcaster's message: its joint order and which values are NaN."""

    def __init__(self, joints: Sequence[str], params: Mapping[str, Any]) -> None:
        model = tuple(joints)
        order = tuple(_SPEC['ros2_control.joints'].check(
            params.get('ros2_control.joints', [])) or model)
        if sorted(order) != sorted(model):
            raise ConfigError(f"ros2_control.joints: {list(order)!r} must name the model's "
                              f'joints {list(model)!r}, each once')
        self.names = order
        self.index = np.array([model.index(name) for name in order], dtype=np.intp)
        masks = []
        for name in ('ros2_control.without_velocity', 'ros2_control.without_effort'):
            without = _SPEC[name].check(params.get(name, []))
            unknown = sorted(set(without) - set(model))
            if unknown:
                raise ConfigError(f'{name}: {unknown!r} are not joints of the model '
                                  f'({", ".join(model)})')
            masks.append(np.array([joint not in without for joint in order], dtype=bool))
        self.has_velocity, self.has_effort = masks

    def arrays(self, position: np.ndarray, velocity: np.ndarray | None, effort: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, effort) in the broadcaster's order, NaN where the joint has
        no such interface (velocity NaN too where the model measures none)."""
        index = self.index
        nan = np.nan
        vel = (np.full(index.size, nan) if velocity is None
               else np.where(self.has_velocity, np.asarray(velocity, dtype=float)[index], nan))
        eff = np.where(self.has_effort, np.asarray(effort, dtype=float)[index], nan)
        return np.asarray(position, dtype=float)[index], vel, eff


class ForwardCommandDriver(RealtimeDriver):
    """Real time through forward_command_controller (module docstring): at each update the
    state is published first (read, joint_state_broadcaster), the latest command received
    is written (write) and only then is the model stepped over the coming period under it
    (:meth:`advance`, called by the node after the publish): the command for a period is
    known at its start, so the state goes out at the update instant and the controller has
    the whole period to answer. The effort reported is the one applied over the period the
    state closes. The brake holds the arm until the update that writes the first command;
    with no command for ``command_timeout`` the watchdog acts as in
    :class:`~tdc_plant_sim.drivers.RealtimeDriver`."""

    mode = 'realtime'

    def _init_mode(self) -> None:
        super()._init_mode()
        self._latest: tuple[np.ndarray, int | None] | None = None
        self._step_pending = False
        # updates (after the first command) at which no new command had come: the previous
        # one held a second period, i.e. two periods of delay for that state's answer
        self.held_updates = 0

    def command(self, effort: np.ndarray, stamp_ns: int | None, now_s: float) -> Action:
        self._latest = (effort, stamp_ns)           # latest wins
        self._heard(now_s)
        if self.watchdog_active:
            self.watchdog_active = False
            self._log(logging.INFO, 'commands resumed', None)
        return NOTHING

    def tick(self, now_s: float) -> Action:
        """The update at wall time ``now_s``: the state of this instant is published (the
        model was stepped up to it by :meth:`advance`), the latest command written."""
        report = False
        self.step_index += 1                        # the state published now
        self._period_start = now_s
        if self.braked:
            if self._latest is not None:
                self.braked = False
                self._log(logging.INFO, 'first command: brake released at this update', None)
                self._write_latest()
                self._step_pending = True
        else:
            if self._silent(self.sim_time):
                if not self.watchdog_active:
                    report = True
                    self._trip()
            if not (self.watchdog_active and self.on_command_timeout == 'brake'):
                if not self.watchdog_active:
                    self._write_latest()
                self._step_pending = True
        if self.done:
            return Action(finish=True, report=report)
        return Action(publish=True, report=report)

    def advance(self) -> None:
        """After the state is out: step the model over the coming period under the command
        written at this update (the next state reports it as the period's effort)."""
        if not self._step_pending:
            return
        self._step_pending = False
        self._apply_runtime()
        self.plant.step(self.effort, self.period)
        self.reported_effort = np.asarray(self.effort, dtype=float).copy()

    def _trip(self) -> None:
        self._latest = None
        super()._trip()

    def values(self) -> dict[str, str]:
        return {**super().values(), 'held_updates': str(self.held_updates)}

    def timing_values(self) -> dict[str, str]:
        return {**super().timing_values(), 'held_updates': str(self.held_updates)}

    def _write_latest(self) -> None:
        if self._latest is None:
            self.held_updates += 1
            return
        effort, stamp_ns = self._latest
        self._latest = None
        self.effort = effort
        if stamp_ns is not None:
            self.applied.append((stamp_ns, self.state_ns))
