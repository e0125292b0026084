"""The parameters of the two nodes themselves (beyond the laws', references' and plants'
specs), without a ROS import: the offline tools check params files against them too, so a
file written for a node is read the same way by ``tdc sim`` and an unknown name is refused
everywhere.

:data:`LOOP_SPECS` are what :class:`tdc_control.loop.ControlLoop` reads (re-exported by
:mod:`tdc_control.loop`); :data:`CONTROLLER_NODE_SPECS` adds what only the node reads.
"""

from __future__ import annotations

from tdc_control import interface
from tdc_control.params import ParamSpec
from tdc_control.realtime import BUSY_POLL_SPEC, REALTIME_SPECS

COMMAND_TYPES = interface.COMMAND_TYPES
REFERENCE_MODES = ('generator', 'topic', 'trajectory')

# The largest magnitude of a position (rad), velocity (rad/s) or effort accepted even with
# infinite envelope limits: the laws square differences and divide by L², so a finite but
# absurd 1e300 would overflow (or poison TDCIM's integral for thousands of samples).
MAX_SAMPLE_MAGNITUDE = 1e150
INF = float('inf')
# What the real-time plant's drive does when the commands stop (tdc_plant_sim.drivers).
ON_COMMAND_TIMEOUT = ('brake', 'hold', 'zero')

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
    ParamSpec('envelope.velocity_limit', [INF], 'double_array',
              'Sample envelope (rad/s): a reported |velocity| above this (one value, or one '
              'per joint) is rejected (rejected.out_of_envelope). Infinite by default.',
              gt=0.0, finite=False, per_joint=1),
    ParamSpec('envelope.effort_limit', [INF], 'double_array',
              'Sample envelope (N·m or N): a reported |effort| above this (one value, or one '
              'per joint) is rejected (rejected.out_of_envelope). Infinite by default.',
              gt=0.0, finite=False, per_joint=1),
    ParamSpec('use_measured_effort', True, 'bool',
              'Use joint_states.effort (when present and finite) as the applied τ(k−1) of '
              "the time-delay estimate; otherwise the law's own clamped output."),
)

# The one command a managed controller publishes on deactivate (tdc_control.ros.lifecycle).
ON_DEACTIVATE = ('hold', 'zero')

AUTOSTART_SPEC = ParamSpec(
    'autostart', True, 'bool',
    'Managed (lifecycle) node: configure and activate at start-up, so it runs as an '
    'unmanaged node would; false: start unconfigured and wait for ~/change_state '
    '(ros2 lifecycle set NODE configure, activate).', read_only=True)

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
    *LOOP_SPECS,
    *REALTIME_SPECS,
    BUSY_POLL_SPEC,
)

# the keys of tdc_plant_sim.drivers.DRIVERS (a test checks they agree)
PLANT_MODES = ('lockstep', 'realtime')

PLANT_NODE_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('sample_period', 0.001, 'double',
              'Simulation period L (s): one joint_states message per period.',
              min_value=1e-6, max_value=1.0, read_only=True),
    ParamSpec('mode', 'lockstep', 'string',
              'lockstep (wait for the command answering each state; deterministic) or '
              'realtime (wall-clock timer, zero-order hold of the latest command).',
              read_only=True, choices=PLANT_MODES),
    ParamSpec('command_type', interface.JOINT_STATE_COMMAND, 'string',
              'effort_commands type: joint_state or float64_multi_array (joints order).',
              read_only=True, choices=COMMAND_TYPES),
    ParamSpec('command_timeout', 0.1, 'double',
              "realtime: with no command for this long (s) the drive's watchdog acts "
              '(on_command_timeout).',
              min_value=1e-3),
    ParamSpec('on_command_timeout', 'brake', 'string',
              'realtime: what the drive does with no command for command_timeout: brake '
              '(stop and hold where it is, as before the first command), hold (the holding '
              'effort at that position) or zero (no effort: a loaded arm falls).',
              choices=ON_COMMAND_TIMEOUT),
    ParamSpec('duration', 0.0, 'double',
              'Stop after this much simulated time (s); 0: run until shut down.',
              min_value=0.0),
    ParamSpec('lockstep_timeout', 0.05, 'double',
              'lockstep: re-send an unanswered state after this long (s), doubling to 1 s.',
              min_value=1e-4),
    ParamSpec('wait_for_subscribers', 1, 'integer',
              'Send the first state once joint_states has this many subscribers (and '
              'effort_commands a publisher); 0: at once.',
              min_value=0),
    ParamSpec('latency', '0', 'string',
              'lockstep mode: a transport delay between each state and its command, as '
              'tdc sim --latency: seconds (e.g. 0.0003), uniform:LOW:HIGH, normal:MEAN:STD, '
              'bag:DIR or bag-sequence:DIR (seeded by latency_seed); the previous command is '
              'held until the new one arrives and joint_states.effort reports the period mean '
              'of the applied effort. realtime mode: 0 (the transport has its own delay).',
              read_only=True),
    ParamSpec('latency_seed', 0, 'integer', 'Seed of the latency distribution.',
              read_only=True),
    ParamSpec('publish_clock', True, 'bool', 'Publish /clock with the simulation time.',
              read_only=True),
    *REALTIME_SPECS,
)
