"""The TDC controller alone, for a real robot's drives (a managed node).

    ros2 launch tdc_control tdc_controller.launch.py params:=FILE [namespace:=NS]
        [joint_states:=TOPIC] [commands:=TOPIC] [autostart:=true|false]

- ``params``: the controller's ROS parameter file (default: the package's config/tdcim.yaml);
- ``namespace``: the node's namespace (relative topics resolve in it);
- ``joint_states`` / ``commands``: the topics the controller reads the joints' states from
  and writes its efforts to (remaps of ``joint_states`` and ``effort_commands``), e.g.
  ``commands:=/effort_controller/commands`` with ``command_type: float64_multi_array`` for
  ros2_control's JointGroupEffortController;
- ``autostart``: true (default): the launch configures the lifecycle node and activates it
  once configured (ChangeState events, as a lifecycle manager does); false: the node is left
  unconfigured, for a supervisor to configure and activate on ``~/change_state``
  (``ros2 lifecycle set /tdc_controller configure``).

The node's own ``autostart`` parameter is false here: the launch owns the transitions.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.conditions import IfCondition
from launch.events import matches_action
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from lifecycle_msgs.msg import Transition

from tdc_control import interface
from tdc_control.ros.launching import config_file, node_executable


def generate_launch_description():
    autostart = IfCondition(LaunchConfiguration('autostart'))
    controller = LifecycleNode(
        **node_executable(interface.CONTROLLER_NODE), name=interface.CONTROLLER_NODE,
        namespace=LaunchConfiguration('namespace'), output='screen',
        parameters=[LaunchConfiguration('params'), {'autostart': False}],
        remappings=[(interface.JOINT_STATES, LaunchConfiguration('joint_states')),
                    (interface.EFFORT_COMMANDS, LaunchConfiguration('commands'))])
    configure = EmitEvent(condition=autostart, event=ChangeState(
        lifecycle_node_matcher=matches_action(controller),
        transition_id=Transition.TRANSITION_CONFIGURE))
    # after configure only (configuring -> inactive): a later deactivate stays deactivated
    activate = RegisterEventHandler(condition=autostart, event_handler=OnStateTransition(
        target_lifecycle_node=controller, start_state='configuring', goal_state='inactive',
        entities=[EmitEvent(event=ChangeState(
            lifecycle_node_matcher=matches_action(controller),
            transition_id=Transition.TRANSITION_ACTIVATE))]))
    return LaunchDescription([
        DeclareLaunchArgument('params', default_value=config_file(__file__, 'tdcim.yaml'),
                              description='tdc_controller parameter file'),
        DeclareLaunchArgument('namespace', default_value='',
                              description="the controller's namespace"),
        DeclareLaunchArgument('joint_states', default_value=interface.JOINT_STATES,
                              description='the joint states topic (sensor_msgs/JointState)'),
        DeclareLaunchArgument('commands', default_value=interface.EFFORT_COMMANDS,
                              description='the effort commands topic'),
        DeclareLaunchArgument('autostart', default_value='true', choices=['true', 'false'],
                              description='configure and activate the controller'),
        activate,
        controller,
        configure,
    ])
