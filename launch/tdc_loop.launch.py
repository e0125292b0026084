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

The controller configures and activates itself (its ``autostart``); when recording, the
plant starts once the recorder records the controller's topics, and sends its first state
once the controller and the recorder subscribe: the bag holds the run from its first tick
(unless a third joint_states subscriber, e.g. a viewer, was there before the recorder).
"""

from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    ExecuteProcess,
    OpaqueFunction,
    RegisterEventHandler,
)
from launch.event_handlers import OnProcessIO
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from tdc_control import interface
from tdc_control.ros.launching import (
    config_file,
    node_executable,
    recorded_topics,
    recorder_command,
)


def _nodes(context, *args, **kwargs):
    namespace = LaunchConfiguration('namespace').perform(context)
    record = LaunchConfiguration('record').perform(context)
    mode = LaunchConfiguration('mode').perform(context)
    if mode not in ('lockstep', 'realtime'):
        raise ValueError(f"mode: {mode!r} must be 'lockstep' or 'realtime'")
    controller = Node(**node_executable(interface.CONTROLLER_NODE),
                      name=interface.CONTROLLER_NODE, namespace=namespace, output='screen',
                      parameters=[LaunchConfiguration('controller_params')])
    # the plant's first state waits for its joint_states subscribers: the controller, and
    # the recorder when recording
    plant = Node(**node_executable(interface.PLANT_NODE), name=interface.PLANT_NODE,
                 namespace=namespace, output='screen',
                 parameters=[LaunchConfiguration('plant_params'),
                             {'mode': mode, 'wait_for_subscribers': 2 if record else 1}])
    if not record:
        return [controller, plant]
    recorder = ExecuteProcess(cmd=recorder_command(record, namespace), name='recorder',
                              output='screen', additional_env={'PYTHONUNBUFFERED': '1'})
    # The plant starts once the recorder records the controller's topics, so that the bag
    # holds the run from its first tick (as tdc demo starts them).
    waiting = {f'recording {topic} ' for topic in recorded_topics(namespace)[1:3]}
    started = []

    def on_output(event):
        text = event.text.decode(errors='replace')
        waiting.difference_update({line for line in waiting if line in text})
        if not waiting and not started:
            started.append(plant)
            return [plant]
        return None

    return [controller, recorder,
            RegisterEventHandler(OnProcessIO(target_action=recorder, on_stdout=on_output,
                                             on_stderr=on_output))]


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
