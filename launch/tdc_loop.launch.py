"""Plant simulator and TDC controller in one launch (the closed loop of ``tdc demo``).

    ros2 launch tdc_control tdc_loop.launch.py [controller_params:=FILE] [plant_params:=FILE]
        [mode:=lockstep|realtime] [namespace:=NS] [record:=BAG_DIR]

- ``controller_params`` / ``plant_params``: ROS parameter files of ``tdc_controller`` and
  ``tdc_plant_sim`` (default: the package's config/tdcim.yaml on config/arm_1dof.yaml);
- ``mode``: the plant's ``mode`` (lockstep: each state waits for its command; realtime: the
  plant's wall-clock loop);
- ``namespace``: both nodes (and the recorder) in it, e.g. ``/arm``: ``/arm/joint_states``,
  ``/arm/effort_commands``, ``/arm/tdc_controller/controller_state``;
- ``record``: a new bag directory: ``tdc bag record`` of the loop's topics as a third
  process (stopped with the launch: SIGINT, the bag closed complete).

The controller configures and activates itself (its ``autostart``); the plant sends its
first state once the controller (and the recorder, when recording) subscribe.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from tdc_control import interface
from tdc_control.ros.launching import config_file, node_executable, recorder_command


def _nodes(context, *args, **kwargs):
    namespace = LaunchConfiguration('namespace').perform(context)
    record = LaunchConfiguration('record').perform(context)
    mode = LaunchConfiguration('mode').perform(context)
    if mode not in ('lockstep', 'realtime'):
        raise ValueError(f"mode: {mode!r} must be 'lockstep' or 'realtime'")
    subscribers = 2 if record else 1       # the controller, and the recorder
    actions = [
        Node(**node_executable(interface.CONTROLLER_NODE), name=interface.CONTROLLER_NODE,
             namespace=namespace, output='screen',
             parameters=[LaunchConfiguration('controller_params')]),
        Node(**node_executable(interface.PLANT_NODE), name=interface.PLANT_NODE,
             namespace=namespace, output='screen',
             parameters=[LaunchConfiguration('plant_params'),
                         {'mode': mode, 'wait_for_subscribers': subscribers}]),
    ]
    if record:
        actions.append(ExecuteProcess(cmd=recorder_command(record, namespace), name='recorder',
                                      output='screen', sigterm_timeout='10'))
    return actions


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('controller_params', default_value=config_file(__file__,
                                                                            'tdcim.yaml'),
                              description='tdc_controller parameter file'),
        DeclareLaunchArgument('plant_params', default_value=config_file(__file__,
                                                                       'arm_1dof.yaml'),
                              description='tdc_plant_sim parameter file'),
        DeclareLaunchArgument('mode', default_value='lockstep',
                              choices=['lockstep', 'realtime'],
                              description="the plant's mode"),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of both nodes (and of the recorded topics)'),
        DeclareLaunchArgument('record', default_value='',
                              description='record the loop to this new bag directory '
                              "('': no bag)"),
        OpaqueFunction(function=_nodes),
    ])
