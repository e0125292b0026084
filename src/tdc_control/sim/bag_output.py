"""Write an in-process run (:class:`tdc_control.sim.simulate.SimResult`) as the bag a live
lockstep run records: the same topics, types and stamps, so ``tdc plot``/``tdc rerun`` read
both alike.

Per tick k (t = k·L, the plant's sim time from 0, as ``tdc_plant_sim`` stamps it):

- ``/clock`` (rosgraph_msgs/Clock) = t;
- ``/joint_states`` (sensor_msgs/JointState): stamp t, θ(k), θ̇(k) (empty where the plant
  measures none), effort = the effort the plant reports it applied over the last period
  (``SimResult.applied_effort``: the holding effort at k = 0, then τ(k−1));
- ``/effort_commands`` (sensor_msgs/JointState): stamp t, name + τ(k);
- ``/tdc_controller/controller_state`` (control_msgs/JointTrajectoryControllerState, as the
  node publishes it: reference θ_d, feedback θ and θ̇, error, output τ; stamp t) where
  control_msgs' definitions are installed, else the law's layout as before;
- ``/tdc_controller/law_state`` (std_msgs/Float64MultiArray, :mod:`tdc_control.
  state_layout`);
- ``/diagnostics`` (diagnostic_msgs/DiagnosticArray) once per simulated second, as the
  controller node's 1 Hz timer does;
- with a latency (``SimResult.command_applied_s``), ``/tdc_plant_sim/applied_commands``
  (sensor_msgs/TimeReference): stamp = when τ(k) took effect, time_ref = its stamp k·L, at
  the tick that closes the period it took effect in, as the plant node publishes it.

``log_time`` = ``publish_time`` = t. The CDR bytes come from :mod:`tdc_control.bag.cdr`
(rosbags' serialiser on the installed definitions), not from rclpy's ``serialize_message``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from tdc_control import interface
from tdc_control.bag import schema
from tdc_control.bag.cdr import typestore
from tdc_control.bag.metadata import BagError, BagMetadata, default_qos
from tdc_control.bag.writer import BagWriter
from tdc_control.laws.base import LawInternals
from tdc_control.loop.state_layout import layout_for, pack
from tdc_control.sim.simulate import SimResult

JOINT_STATES = interface.JOINT_STATES_TOPIC
EFFORT_COMMANDS = interface.EFFORT_COMMANDS_TOPIC
CONTROLLER_STATE = interface.CONTROLLER_STATE_TOPIC
LAW_STATE = interface.LAW_STATE_TOPIC
JTC_STATE_TYPE = interface.JTC_STATE_TYPE
CLOCK = interface.CLOCK_TOPIC
DIAGNOSTICS = interface.DIAGNOSTICS_TOPIC
APPLIED_COMMANDS = interface.APPLIED_COMMANDS_TOPIC
TIME_REFERENCE = interface.APPLIED_COMMANDS_TYPE
TOPICS = {
    CLOCK: 'rosgraph_msgs/msg/Clock',
    JOINT_STATES: 'sensor_msgs/msg/JointState',
    EFFORT_COMMANDS: 'sensor_msgs/msg/JointState',
    CONTROLLER_STATE: 'std_msgs/msg/Float64MultiArray',
    LAW_STATE: 'std_msgs/msg/Float64MultiArray',
    DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
}


def write_sim_bag(result: SimResult, output: str | Path,
                  compression: str = 'zstd') -> BagMetadata:
    """Write ``result`` to the new bag directory ``output``; returns its metadata."""
    if result.applied_effort is None:
        raise ValueError('write_sim_bag: the run has no applied_effort (joint_states.effort)')
    topics = dict(TOPICS)
    if jtc_state_definition_installed():
        topics[CONTROLLER_STATE] = JTC_STATE_TYPE
    jtc = topics[CONTROLLER_STATE] == JTC_STATE_TYPE
    store = typestore(*topics.values(), TIME_REFERENCE)
    types = store.types
    time_t, header_t = types['builtin_interfaces/msg/Time'], types['std_msgs/msg/Header']
    joint_t = types['sensor_msgs/msg/JointState']
    array_t = types['std_msgs/msg/Float64MultiArray']
    layout_t, dim_t = types['std_msgs/msg/MultiArrayLayout'], types[
        'std_msgs/msg/MultiArrayDimension']
    clock_t = types['rosgraph_msgs/msg/Clock']
    serialize = store.serialize_cdr

    names = list(result.joint_names)
    n = len(names)
    layout = layout_for(names)
    dims = layout_t([dim_t(layout.field_label, layout.n_fields, layout.n_fields * n),
                     dim_t(layout.joint_label, n, n)], 0)
    period_ns = int(round(result.sample_period * 1e9))
    applied = result.applied_effort
    has_velocity = ~np.isnan(result.velocity).any(axis=1)
    empty = np.zeros(0)
    position_prev = np.vstack((result.position[:1], result.position[:-1]))
    error_star = result.reference - 2.0 * result.position + position_prev   # 000-eq. (26)

    applied_commands = _applied_commands(result, period_ns)
    time_reference_t = types[TIME_REFERENCE]
    written = 0

    writer = BagWriter(output, compression)
    try:
        for topic, type_name in topics.items():
            writer.add_topic(topic, type_name, [default_qos()])
        if applied_commands:
            writer.add_topic(APPLIED_COMMANDS, TIME_REFERENCE, [default_qos()])
        for k in range(len(result.time_s)):
            t_ns = k * period_ns
            stamp = time_t(*divmod(t_ns, 1_000_000_000))
            header = header_t(stamp, '')
            writer.write(CLOCK, bytes(serialize(clock_t(stamp), clock_t.__msgtype__)), t_ns)
            while written < len(applied_commands) and applied_commands[written][0] < t_ns:
                at_ns, command_ns = applied_commands[written]
                written += 1
                record = time_reference_t(header_t(time_t(*divmod(at_ns, 1_000_000_000)), ''),
                                          time_t(*divmod(command_ns, 1_000_000_000)),
                                          interface.APPLIED_COMMANDS_SOURCE)
                writer.write(APPLIED_COMMANDS,
                             bytes(serialize(record, time_reference_t.__msgtype__)), t_ns)
            state = joint_t(header, names, result.position[k],
                            result.velocity[k] if has_velocity[k] else empty, applied[k])
            writer.write(JOINT_STATES, bytes(serialize(state, joint_t.__msgtype__)), t_ns)
            # a sample the controller skipped (a replay): nothing answers it
            if result.answered is None or result.answered[k]:
                command = joint_t(header, names, empty, empty, result.effort[k])
                writer.write(EFFORT_COMMANDS, bytes(serialize(command, joint_t.__msgtype__)),
                             t_ns)
                internals = LawInternals(
                    result.reference[k], result.position[k],
                    result.reference[k] - result.position[k], error_star[k],
                    result.time_delay_estimate[k], result.effort_unsaturated[k],
                    result.effort[k])
                data = bytes(serialize(array_t(dims, pack(t_ns * 1e-9, internals)),
                                       array_t.__msgtype__))
                writer.write(LAW_STATE, data, t_ns)
                if jtc:
                    data = _jtc_state(store, header, names, result, k,
                                      result.velocity[k] if has_velocity[k] else empty)
                writer.write(CONTROLLER_STATE, data, t_ns)
            if t_ns % 1_000_000_000 < period_ns:
                writer.write(DIAGNOSTICS, _diagnostics(store, header, result), t_ns)
    finally:
        metadata = writer.close()
    return metadata


def jtc_state_definition_installed() -> bool:
    """Whether control_msgs' JointTrajectoryControllerState definition is installed (the
    bag's schema and the serialiser need it)."""
    try:
        schema.message_definition(JTC_STATE_TYPE)
    except BagError:
        return False
    return True


def _jtc_state(store: Any, header: Any, names: list[str], result: SimResult, k: int,
               velocity: np.ndarray) -> bytes:
    """Tick ``k`` as the node's ~/controller_state (tdc_control.ros.controller_state)."""
    types = store.types
    point_t = types['trajectory_msgs/msg/JointTrajectoryPoint']
    multi_t = types['trajectory_msgs/msg/MultiDOFJointTrajectoryPoint']
    duration_t = types['builtin_interfaces/msg/Duration']
    state_t = types[JTC_STATE_TYPE]
    empty = np.zeros(0)

    def point(positions: np.ndarray = empty, velocities: np.ndarray = empty,
              effort: np.ndarray = empty) -> Any:
        return point_t(positions=positions, velocities=velocities, accelerations=empty,
                       effort=effort, time_from_start=duration_t(0, 0))

    def multi() -> Any:
        return multi_t(transforms=[], velocities=[], accelerations=[],
                       time_from_start=duration_t(0, 0))

    reference, position = result.reference[k], result.position[k]
    msg = state_t(header=header, joint_names=names, reference=point(reference),
                  feedback=point(position, velocity), error=point(reference - position),
                  output=point(effort=result.effort[k]), multi_dof_joint_names=[],
                  multi_dof_reference=multi(), multi_dof_feedback=multi(),
                  multi_dof_error=multi(), multi_dof_output=multi(),
                  speed_scaling_factor=1.0)
    return bytes(store.serialize_cdr(msg, JTC_STATE_TYPE))


def _applied_commands(result: SimResult, period_ns: int) -> list[tuple[int, int]]:
    """(when τ(k) took effect, k·L) in ns, in the order they took effect; those of the last
    period (closed by no recorded tick) left out, as a live run ends."""
    if result.command_applied_s is None:
        return []
    applied = [(int(round(at_s * 1e9)), k * period_ns)
               for k, at_s in enumerate(result.command_applied_s.tolist())
               if math.isfinite(at_s)]
    return sorted(applied)


def _diagnostics(store: Any, header: Any, result: SimResult) -> bytes:
    types = store.types
    status_t = types['diagnostic_msgs/msg/DiagnosticStatus']
    value_t = types['diagnostic_msgs/msg/KeyValue']
    array_t = types['diagnostic_msgs/msg/DiagnosticArray']
    status = status_t(0, 'tdc_controller: control loop', 'running (in-process simulation)',
                      'tdc sim', [value_t('law', result.law),
                                  value_t('sample_period', f'{result.sample_period:g}')])
    return bytes(store.serialize_cdr(array_t(header, [status]), array_t.__msgtype__))
