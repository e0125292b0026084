"""A reference model of ros2_controllers' joint_trajectory_controller (branch jazzy), written
for the tests from its C++ source, not from tdc_control.reference.trajectory:

- ``joint_trajectory_controller/src/trajectory.cpp``: ``Trajectory::update``,
  ``set_point_before_trajectory_msg``, ``sample`` (with ``last_sample_idx_``),
  ``interpolate_between_points`` (power sums, as there), ``deduce_from_derivatives``;
- ``joint_trajectory_controller.cpp``: ``validate_trajectory_msg`` (returns JTC's log
  line), ``topic_callback``, ``update`` (``traj_time_`` counting periods, ``command_next_``
  one update period ahead becoming ``last_commanded_state_`` at ``last_commanded_time_``),
  ``fill_partial_goal``, ``sort_to_local_joint_order``, ``on_activate`` (hold position),
  ``set_hold_position`` / ``init_hold_position_msg``.

Configured as an effort JTC: command interface ``effort``, state interfaces ``position`` and
``velocity`` (no acceleration state), no URDF (no angle wrap-around), tolerances and
``cmd_timeout`` at their defaults (0: no checks), ``interpolation_method: splines``,
``allow_integration_in_goal_trajectories: false``. Efforts are not modelled (they do not
touch positions, velocities or accelerations). Times are integer nanoseconds (rclcpp::Time);
a message is a dict of lists, an empty list "not given", like the C++ vectors.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

FLOAT_EPSILON = 1.1920928955078125e-07     # std::numeric_limits<float>::epsilon()


@dataclass
class Point:
    """trajectory_msgs/JointTrajectoryPoint (time_from_start in ns)."""

    positions: list[float] = field(default_factory=list)
    velocities: list[float] = field(default_factory=list)
    accelerations: list[float] = field(default_factory=list)
    time_from_start: int = 0


@dataclass
class Msg:
    """trajectory_msgs/JointTrajectory (header.stamp in ns)."""

    joint_names: list[str]
    points: list[Point]
    stamp: int = 0


def seconds(ns: int) -> float:
    return ns / 1e9


class Trajectory:
    def __init__(self) -> None:
        self.trajectory_msg: Msg | None = None
        self.trajectory_start_time = 0
        self.time_before_traj_msg = 0
        self.state_before_traj_msg = Point()
        self.sampled_already = False
        self.last_sample_idx = 0

    def update(self, msg: Msg) -> None:
        self.trajectory_msg = msg
        self.trajectory_start_time = msg.stamp
        self.sampled_already = False
        self.last_sample_idx = 0

    def set_point_before_trajectory_msg(self, current_time: int, current_point: Point) -> None:
        assert self.trajectory_msg is not None
        self.time_before_traj_msg = current_time
        self.state_before_traj_msg = copy.deepcopy(current_point)
        first = self.trajectory_msg.points[0]
        if not current_point.velocities and first.velocities:
            self.state_before_traj_msg.velocities = [0.0] * len(first.velocities)
        if not current_point.accelerations and first.accelerations:
            self.state_before_traj_msg.accelerations = [0.0] * len(first.accelerations)
        # wraparound_joint: no continuous joints without a URDF

    def sample(self, sample_time: int, output: Point, monotonic: bool = True
               ) -> tuple[bool, Point, int, int]:
        """(valid, output_state, start segment index, end segment index); the output is the
        one passed in when the sample is not valid (JTC leaves it untouched)."""
        msg = self.trajectory_msg
        assert msg is not None
        points = msg.points
        end = len(points)
        if not points:
            return False, output, end, end
        if not self.sampled_already:
            if seconds(self.trajectory_start_time) == 0.0:
                self.trajectory_start_time = sample_time
            self.sampled_already = True
        if sample_time < self.time_before_traj_msg:
            return False, output, end, end
        output = Point()
        first = points[0]
        first_point_timestamp = self.trajectory_start_time + first.time_from_start
        if sample_time < first_point_timestamp:
            self.deduce_from_derivatives(
                self.state_before_traj_msg, first, len(self.state_before_traj_msg.positions),
                seconds(first_point_timestamp - self.time_before_traj_msg))
            self.interpolate_between_points(self.time_before_traj_msg,
                                            self.state_before_traj_msg,
                                            first_point_timestamp, first, sample_time, output)
            return True, output, 0, 0
        last_idx = len(points) - 1
        for i in range(self.last_sample_idx, last_idx):
            point, next_point = points[i], points[i + 1]
            t0 = self.trajectory_start_time + point.time_from_start
            t1 = self.trajectory_start_time + next_point.time_from_start
            if t0 <= sample_time < t1:
                self.deduce_from_derivatives(point, next_point,
                                             len(self.state_before_traj_msg.positions),
                                             seconds(t1 - t0))
                self.interpolate_between_points(t0, point, t1, next_point, sample_time, output)
                if monotonic:
                    self.last_sample_idx = i
                return True, output, i, i + 1
        self.last_sample_idx = last_idx
        output = copy.deepcopy(points[-1])
        if not output.velocities:
            output.velocities = [0.0] * len(output.positions)
        if not output.accelerations:
            output.accelerations = [0.0] * len(output.positions)
        return True, output, last_idx, end

    @staticmethod
    def interpolate_between_points(time_a: int, state_a: Point, time_b: int, state_b: Point,
                                   sample_time: int, output: Point) -> None:
        duration_so_far = sample_time - time_a
        duration_btwn_points = time_b - time_a
        dim = len(state_a.positions)
        output.positions = [0.0] * dim
        output.velocities = [0.0] * dim
        output.accelerations = [0.0] * dim
        has_velocity = bool(state_a.velocities) and bool(state_b.velocities)
        has_accel = bool(state_a.accelerations) and bool(state_b.accelerations)
        if seconds(duration_so_far) < 0.0:
            duration_so_far = 0
            has_velocity = has_accel = False
        if seconds(duration_so_far) > seconds(duration_btwn_points):
            duration_so_far = duration_btwn_points
            has_velocity = has_accel = False
        t = [seconds(duration_so_far) ** i for i in range(6)]
        T = [seconds(duration_btwn_points) ** i for i in range(6)]
        big_t = seconds(duration_btwn_points)
        if not has_velocity and not has_accel:
            for i in range(dim):
                c = [state_a.positions[i], 0.0]
                if big_t != 0.0:
                    c[1] = (state_b.positions[i] - state_a.positions[i]) / big_t
                output.positions[i] = t[0] * c[0] + t[1] * c[1]
                output.velocities[i] = t[0] * c[1]
        elif has_velocity and not has_accel:
            for i in range(dim):
                p0, v0 = state_a.positions[i], state_a.velocities[i]
                p1, v1 = state_b.positions[i], state_b.velocities[i]
                c = [p0, v0, 0.0, 0.0]
                if big_t != 0.0:
                    c[2] = (-3.0 * p0 + 3.0 * p1 - 2.0 * v0 * T[1] - v1 * T[1]) / T[2]
                    c[3] = (2.0 * p0 - 2.0 * p1 + v0 * T[1] + v1 * T[1]) / T[3]
                output.positions[i] = t[0] * c[0] + t[1] * c[1] + t[2] * c[2] + t[3] * c[3]
                output.velocities[i] = t[0] * c[1] + t[1] * 2.0 * c[2] + t[2] * 3.0 * c[3]
                output.accelerations[i] = t[0] * 2.0 * c[2] + t[1] * 6.0 * c[3]
        elif has_velocity and has_accel:
            for i in range(dim):
                p0, v0, a0 = state_a.positions[i], state_a.velocities[i], state_a.accelerations[i]
                p1, v1, a1 = state_b.positions[i], state_b.velocities[i], state_b.accelerations[i]
                c = [p0, v0, 0.5 * a0, 0.0, 0.0, 0.0]
                if big_t != 0.0:
                    c[3] = (-20.0 * p0 + 20.0 * p1 - 3.0 * a0 * T[2] + a1 * T[2]
                            - 12.0 * v0 * T[1] - 8.0 * v1 * T[1]) / (2.0 * T[3])
                    c[4] = (30.0 * p0 - 30.0 * p1 + 3.0 * a0 * T[2] - 2.0 * a1 * T[2]
                            + 16.0 * v0 * T[1] + 14.0 * v1 * T[1]) / (2.0 * T[4])
                    c[5] = (-12.0 * p0 + 12.0 * p1 - a0 * T[2] + a1 * T[2]
                            - 6.0 * v0 * T[1] - 6.0 * v1 * T[1]) / (2.0 * T[5])
                output.positions[i] = sum(t[k] * c[k] for k in range(6))
                output.velocities[i] = (t[0] * c[1] + t[1] * 2.0 * c[2] + t[2] * 3.0 * c[3]
                                        + t[3] * 4.0 * c[4] + t[4] * 5.0 * c[5])
                output.accelerations[i] = (t[0] * 2.0 * c[2] + t[1] * 6.0 * c[3]
                                           + t[2] * 12.0 * c[4] + t[3] * 20.0 * c[5])
        # accelerations without velocities: no branch, the zeros above stay

    @staticmethod
    def deduce_from_derivatives(first: Point, second: Point, dim: int, delta_t: float) -> None:
        if not second.positions:
            second.positions = [0.0] * dim
            if not first.velocities:
                first.velocities = [0.0] * dim
            if not second.velocities:
                second.velocities = [0.0] * dim
                if not first.accelerations:
                    first.accelerations = [0.0] * dim
                for i in range(dim):
                    second.velocities[i] = first.velocities[i] + (
                        first.accelerations[i] + second.accelerations[i]) * 0.5 * delta_t
            for i in range(dim):
                second.positions[i] = first.positions[i] + (
                    first.velocities[i] + second.velocities[i]) * 0.5 * delta_t


class JtcModel:
    """The controller: ``activate`` (on_activate), ``topic_callback`` (at the node clock
    ``now``), ``update`` per control cycle (returns state_desired_)."""

    def __init__(self, joints: list[str], update_period_ns: int,
                 allow_partial_joints_goal: bool = False,
                 allow_nonzero_velocity_at_trajectory_end: bool = False,
                 interpolate_from_desired_state: bool = False) -> None:
        self.joints = list(joints)
        self.dof = len(joints)
        self.update_period = update_period_ns
        self.allow_partial_joints_goal = allow_partial_joints_goal
        self.allow_nonzero_velocity_at_trajectory_end = allow_nonzero_velocity_at_trajectory_end
        self.interpolate_from_desired_state = interpolate_from_desired_state
        self.current_trajectory = Trajectory()
        self.new_trajectory_msg: Msg | None = None
        self.state_current = Point()
        self.state_desired = Point()
        self.last_commanded_state = Point()
        self.last_commanded_time = 0
        self.traj_time = 0
        self.hardware: tuple[list[float], list[float]] = ([], [])
        self.last_time = 0

    # -- on_activate ---------------------------------------------------------------
    def activate(self, positions: list[float], velocities: list[float]) -> None:
        self.hardware = (list(positions), list(velocities))
        self.current_trajectory = Trajectory()
        self.new_trajectory_msg = None
        self.read_state_from_state_interfaces(self.state_current)
        self.read_state_from_state_interfaces(self.last_commanded_state)
        self.last_commanded_time = 0
        self.new_trajectory_msg = self.set_hold_position()

    def set_hold_position(self) -> Msg:
        # init_hold_position_msg: stamp 0, one point, no velocities / accelerations (an
        # effort interface only resizes the efforts)
        return Msg(list(self.joints), [Point(positions=list(self.state_current.positions))], 0)

    def read_state_from_state_interfaces(self, state: Point) -> None:
        state.positions = list(self.hardware[0])
        state.velocities = list(self.hardware[1])     # velocity state interface
        state.accelerations = []                      # no acceleration state interface

    # -- topic -----------------------------------------------------------------------
    def topic_callback(self, msg: Msg, now: int) -> str | None:
        """None if accepted (replaces the next trajectory), else JTC's error log line."""
        error = self.validate_trajectory_msg(msg, now)
        if error is None:
            self.new_trajectory_msg = copy.deepcopy(msg)
        return error

    def validate_trajectory_msg(self, trajectory: Msg, now: int) -> str | None:
        if not self.allow_partial_joints_goal and len(trajectory.joint_names) != self.dof:
            return "Joints on incoming trajectory don't match the controller joints."
        if not trajectory.joint_names:
            return 'Empty joint names on incoming trajectory.'
        if not trajectory.points:
            return 'Empty trajectory received.'
        for name in trajectory.joint_names:
            if name not in self.joints:
                return f"Incoming joint {name} doesn't match the controller's joints."
        if not self.allow_nonzero_velocity_at_trajectory_end:
            for i, v in enumerate(trajectory.points[-1].velocities):
                if abs(v) > FLOAT_EPSILON:
                    return f'Velocity of last trajectory point of joint {i} is not zero'
        if seconds(trajectory.stamp) != 0.0:
            end_time = trajectory.stamp + trajectory.points[-1].time_from_start
            if end_time < now:
                return 'Received trajectory with non-zero start time that ends in the past'
        previous = 0
        for i, point in enumerate(trajectory.points):
            if i > 0 and point.time_from_start <= previous:
                return f'Time between points {i - 1} and {i} is not strictly increasing'
            previous = point.time_from_start
            count = len(trajectory.joint_names)
            for name, values, allow_empty in (('positions', point.positions, False),
                                              ('velocities', point.velocities, True),
                                              ('accelerations', point.accelerations, True)):
                if not (allow_empty and not values) and len(values) != count:
                    return f'Mismatch between joint_names size and {name} at point #{i}.'
            # efforts: allowed with the effort command interface (not modelled)
        return None

    # -- update ----------------------------------------------------------------------
    def fill_partial_goal(self, msg: Msg) -> None:
        if self.dof == len(msg.joint_names):
            return
        for index in range(self.dof):
            if self.joints[index] in msg.joint_names:
                continue
            msg.joint_names.append(self.joints[index])
            for point in msg.points:
                if point.positions:
                    # no position command interface: the current state
                    point.positions.append(self.hardware[0][index])
                if point.velocities:
                    point.velocities.append(0.0)
                if point.accelerations:
                    point.accelerations.append(0.0)

    def sort_to_local_joint_order(self, msg: Msg) -> None:
        mapping = [self.joints.index(name) for name in msg.joint_names]

        def remap(values: list[float]) -> list[float]:
            if not values:
                return values
            if len(values) != len(mapping):
                return values
            output = [0.0] * len(mapping)
            for index, map_index in enumerate(mapping):
                output[map_index] = values[index]
            return output
        for point in msg.points:
            point.positions = remap(point.positions)
            point.velocities = remap(point.velocities)
            point.accelerations = remap(point.accelerations)

    def update(self, time: int, positions: list[float], velocities: list[float]) -> Point:
        period = time - self.last_time
        self.last_time = time
        self.hardware = (list(positions), list(velocities))
        if self.new_trajectory_msg is not None and (
                self.current_trajectory.trajectory_msg is not self.new_trajectory_msg):
            self.fill_partial_goal(self.new_trajectory_msg)
            self.sort_to_local_joint_order(self.new_trajectory_msg)
            self.current_trajectory.update(self.new_trajectory_msg)
        self.read_state_from_state_interfaces(self.state_current)
        if self.current_trajectory.trajectory_msg is not None:
            if not self.current_trajectory.sampled_already:
                if self.interpolate_from_desired_state:
                    if abs(seconds(self.last_commanded_time)) < FLOAT_EPSILON:
                        self.last_commanded_time = time
                    self.current_trajectory.set_point_before_trajectory_msg(
                        self.last_commanded_time, self.last_commanded_state)
                else:
                    self.current_trajectory.set_point_before_trajectory_msg(
                        time, self.state_current)
                self.traj_time = time
            else:
                self.traj_time += period
            _, self.state_desired, _, _ = self.current_trajectory.sample(
                self.traj_time, self.state_desired)
            valid, command_next, _, _ = self.current_trajectory.sample(
                self.traj_time + self.update_period, Point(), False)
            if valid:
                self.last_commanded_state = command_next
                self.last_commanded_time = time
        return self.state_desired
