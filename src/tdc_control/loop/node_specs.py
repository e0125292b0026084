"""The parameters of the two nodes themselves (beyond the laws', references' and plants'
specs), without a ROS import: the offline tools check params files against them too, so a
file written for a node is read the same way by ``tdc sim`` and an unknown name is refused
everywhere.

:data:`LOOP_SPECS` are what :class:`tdc_control.loop.control_loop.ControlLoop` reads;
:data:`CONTROLLER_NODE_SPECS` adds what only the node reads.
"""

from __future__ import annotations

from tdc_control import interface
from tdc_control.loop.realtime_specs import BUSY_POLL_SPEC, REALTIME_SPECS
from tdc_control.params import ParamSpec

COMMAND_TYPES = interface.COMMAND_TYPES


REFERENCE_MODES = ('generator', 'topic', 'trajectory')


# The largest magnitude of a position (rad), velocity (rad/s) or effort accepted even with
# infinite envelope limits: the laws square differences and divide by L², so a finite but
# absurd 1e300 would overflow (or poison TDCIM's integral for thousands of samples).
MAX_SAMPLE_MAGNITUDE = 1e150


INF = float('inf')


LOOP_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('reference.mode', 'generator', 'string',
              'Where θ_d comes from: generator (reference.generator at the tick time), topic '
              '(~/reference JointState stream, interpolated at the tick stamp) or trajectory '
              '(~/joint_trajectory, sampled like joint_trajectory_controller).',
              choices=REFERENCE_MODES),
    ParamSpec('allow_partial_joints_goal', False, 'bool',
              'trajectory mode, as joint_trajectory_controller: accept a trajectory naming only '
              'some joints (the others hold their measured position).'),
    ParamSpec('allow_nonzero_velocity_at_trajectory_end', False, 'bool',
              'trajectory mode, as joint_trajectory_controller: accept a last point with a '
              'non-zero velocity.'),
    ParamSpec('interpolate_from_desired_state', False, 'bool',
              'trajectory mode, as joint_trajectory_controller: a new trajectory starts from '
              'the last θ_d instead of the measured state.'),
    ParamSpec('reference.timeout', 0.5, 'double',
              'topic mode: hold the last reference sample for at most this long (s); beyond '
              'it the reference is stale (still held, reported).', min_value=1e-6),
    ParamSpec('state_timeout', 0.5, 'double',
              'No joint_states for this long (s, wall time): fault state, diagnostics ERROR.',
              min_value=1e-3, max_value=3600.0),
    ParamSpec('max_stamp_gap', -1.0, 'double',
              'A stamp step above this (s) is a gap in the samples: fault, history '
              're-initialised from the resumed sample. A shorter step above 1.5·sample_period '
              '(a skipped sample) re-initialises the history too — the difference quotients '
              'of the time-delay estimate assume steps of L — but is only counted. A stamp '
              'behind the last by at most this is a late (reordered) sample: rejected. '
              'Negative (default): 10·sample_period; 0 disables.'),
    ParamSpec('envelope.position_limits', [-INF, INF], 'double_array',
              'Sample envelope (rad): [low, high] for every joint, or low1, high1, low2, '
              'high2, … per joint. A joint_states position outside is rejected '
              '(rejected.out_of_envelope), never fed to the law. Infinite by default; any '
              f'|value| > {MAX_SAMPLE_MAGNITUDE:g} is rejected regardless.', finite=False),
    ParamSpec('trajectory_position_limits', [-INF, INF], 'double_array',
              'Position range (rad) of every trajectory point (~/joint_trajectory, '
              '~/follow_joint_trajectory): [low, high] for every joint, or low1, high1, low2, '
              'high2, … per joint; a point outside is refused (position_limit; the action: '
              "INVALID_GOAL). Infinite by default: with a robot_description, its joints' "
              "<limit lower upper>, and a configured range wider than the URDF's is refused.",
              finite=False),
    ParamSpec('envelope.velocity_limit', [INF], 'double_array',
              'Sample envelope (rad/s): a reported |velocity| above this (one value, or one '
              'per joint) is rejected (rejected.out_of_envelope). Infinite by default.',
              gt=0.0, finite=False, per_joint=1),
    ParamSpec('envelope.effort_limit', [INF], 'double_array',
              'Sample envelope (N·m or N): a reported |effort| above this (one value, or one '
              'per joint) is rejected (rejected.out_of_envelope). Infinite by default.',
              gt=0.0, finite=False, per_joint=1),
    ParamSpec('use_measured_effort', True, 'bool',
              'Deprecated: use tde_effort. false is taken as tde_effort: commanded (when '
              'tde_effort is at its default, measured), with a warning; true changes nothing.'),
)


# The one command a managed controller publishes on deactivate (tdc_control.ros.lifecycle).
ON_DEACTIVATE = ('hold', 'zero')


AUTOSTART_SPEC = ParamSpec(
    'autostart', True, 'bool',
    'Managed (lifecycle) node: configure and activate at start-up, so it runs as an '
    'unmanaged node would; false: start unconfigured and wait for ~/change_state '
    '(ros2 lifecycle set NODE configure, activate).', read_only=True)

INVALID_GOAL_RESPONSES = ('reject', 'abort')

CONTROLLER_NODE_SPECS: tuple[ParamSpec, ...] = (
    AUTOSTART_SPEC,
    ParamSpec('on_deactivate', 'hold', 'string',
              'The one effort_commands message published on deactivate, after which none '
              "comes until activate (the drive's watchdog takes over): hold (the last effort "
              'commanded) or zero (no effort).', choices=ON_DEACTIVATE),
    ParamSpec('joints', ['joint1'], 'string_array',
              'Controlled joints, in the order of float64_multi_array commands; matched by '
              'name in joint_states.', read_only=True),
    ParamSpec('command_type', interface.JOINT_STATE_COMMAND, 'string',
              'effort_commands type: joint_state (name + effort, stamp of the state it '
              'answers) or float64_multi_array (joints order, e.g. JointGroupEffortController).',
              read_only=True, choices=COMMAND_TYPES),
    ParamSpec('state_publish_every', 1, 'integer',
              '~/controller_state is published for every this many commands (1: each tick). '
              'It goes out after the command; a larger value spares the tick path and the '
              'network, at the cost of a coarser record.', ge=1, le=1_000_000),
    # ~/follow_joint_trajectory (tdc_control.reference.trajectory_goal): JTC's constraints.*, as
    # arrays in joints order where JTC has constraints.<joint>.trajectory / .goal
    ParamSpec('constraints.trajectory', [0.0], 'double_array',
              'Default path tolerance of a FollowJointTrajectory goal: |θ_d − θ| (rad) per '
              "joint while it runs (0: not checked); a goal's path_tolerance overrides it.",
              ge=0.0, per_joint=1),
    ParamSpec('constraints.goal', [0.0], 'double_array',
              'Default goal tolerance: |θ_d − θ| (rad) per joint at the end (0: not checked); '
              "a goal's goal_tolerance overrides it.", ge=0.0, per_joint=1),
    ParamSpec('constraints.stopped_velocity_tolerance', 0.01, 'double',
              'Default goal tolerance of |θ̇_d − θ̇| (rad/s) at the end (0: not checked).',
              ge=0.0),
    ParamSpec('constraints.goal_time', 0.0, 'double',
              'Default time (s) past the trajectory end to get within the goal tolerance (0: '
              "no limit, the goal waits); a goal's goal_time_tolerance overrides it.", ge=0.0),
    ParamSpec('action_monitor_rate', 20.0, 'double',
              'How often (Hz) a FollowJointTrajectory goal gets feedback and its result, as '
              'JTC.', gt=0.0, le=1000.0, read_only=True),
    ParamSpec('invalid_goal', 'reject', 'string',
              'A FollowJointTrajectory goal whose trajectory is invalid: reject (as JTC: the '
              'goal is refused, the reason logged) or abort (accepted and aborted at once '
              'with its result code INVALID_GOAL, INVALID_JOINTS or OLD_HEADER_TIMESTAMP and '
              'the reason as error_string).', choices=INVALID_GOAL_RESPONSES),
    *LOOP_SPECS,
    *REALTIME_SPECS,
    BUSY_POLL_SPEC,
)
