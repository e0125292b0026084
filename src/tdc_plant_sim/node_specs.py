"""The parameters of the plant node itself (beyond each plant model's), without a ROS
import: the offline tools check params files against them too.
"""

from __future__ import annotations

from tdc_control import interface
from tdc_control.interface import COMMAND_TYPES
from tdc_control.loop.realtime_specs import REALTIME_SPECS
from tdc_control.params import ParamSpec

# What the real-time plant's drive does when the commands stop (tdc_plant_sim.drivers).
ON_COMMAND_TIMEOUT = ('brake', 'hold', 'zero')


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
