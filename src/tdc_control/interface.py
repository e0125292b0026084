"""The package's ROS interface as names: nodes, topics, command types (no ROS import).

Relative topic names resolve in the node's namespace (``joint_states``), ``~/`` ones in the
node's own (``/tdc_controller/controller_state``); tools that read bags or subscribe from
outside use the absolute forms (``*_TOPIC``) of a node in the root namespace.
"""

from __future__ import annotations

CONTROLLER_NODE = 'tdc_controller'
PLANT_NODE = 'tdc_plant_sim'

# as the nodes create them
JOINT_STATES = 'joint_states'
EFFORT_COMMANDS = 'effort_commands'
CONTROLLER_STATE = '~/controller_state'
# the law's internals (tdc_control.state_layout) beside a control_msgs ~/controller_state
LAW_STATE = '~/law_state'
FOLLOW_JOINT_TRAJECTORY = '~/follow_joint_trajectory'
# control_msgs/srv/QueryTrajectoryState: the running trajectory's desired state at a time
QUERY_STATE = '~/query_state'
REFERENCE = '~/reference'
JOINT_TRAJECTORY = '~/joint_trajectory'
DIAGNOSTICS = '/diagnostics'
CLOCK = '/clock'
# the plant's record of when each command took effect (sensor_msgs/TimeReference: stamp =
# the plant's time then, time_ref = the command's stamp, source = APPLIED_COMMANDS_SOURCE)
APPLIED_COMMANDS = '~/applied_commands'
APPLIED_COMMANDS_TYPE = 'sensor_msgs/msg/TimeReference'
APPLIED_COMMANDS_SOURCE = EFFORT_COMMANDS

# as they appear in the graph and in bags
JOINT_STATES_TOPIC = f'/{JOINT_STATES}'
EFFORT_COMMANDS_TOPIC = f'/{EFFORT_COMMANDS}'
CONTROLLER_STATE_TOPIC = f'/{CONTROLLER_NODE}/controller_state'
LAW_STATE_TOPIC = f'/{CONTROLLER_NODE}/law_state'
CLOCK_TOPIC = CLOCK
APPLIED_COMMANDS_TOPIC = f'/{PLANT_NODE}/applied_commands'
DIAGNOSTICS_TOPIC = DIAGNOSTICS

# effort_commands message types: sensor_msgs/JointState (name + effort, stamped with the
# state it answers) or std_msgs/Float64MultiArray (joints order, JointGroupEffortController)
JOINT_STATE_COMMAND = 'joint_state'
FLOAT64_MULTI_ARRAY_COMMAND = 'float64_multi_array'
COMMAND_TYPES = (JOINT_STATE_COMMAND, FLOAT64_MULTI_ARRAY_COMMAND)

# ~/controller_state: control_msgs' type where control_msgs is importable (what
# joint_trajectory_controller publishes), else the state layout; ~/law_state: the layout
JTC_STATE_TYPE = 'control_msgs/msg/JointTrajectoryControllerState'
LAYOUT_STATE_TYPE = 'std_msgs/msg/Float64MultiArray'
