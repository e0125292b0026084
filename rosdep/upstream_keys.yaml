# Keys package.xml takes from upstream: rosdep keys defined in ros/rosdistro's rosdep/*.yaml and
# ROS packages released into Jazzy (rosdistro jazzy/distribution.yaml). Checked on the date
# below against the files named; test/test_rosdep_keys.py holds package.xml to this list and to
# rosdep/tdc_control.yaml (the keys upstream does not have).
checked: 2026-12-15
sources:
  rosdep: [rosdep/python.yaml, rosdep/base.yaml]
  ros_packages: [jazzy/distribution.yaml]
rosdep:
  - python3-hypothesis
  - python3-matplotlib
  - python3-mujoco-pip
  - python3-numpy
  - python3-pytest
  - python3-rosbags-pip
  - python3-scipy
  - python3-tqdm
  - python3-websockets
  - python3-yaml
# looked up and absent upstream on that date (defined in rosdep/tdc_control.yaml instead)
absent:
  - python3-control
  - python3-control-pip
  - python3-dask-distributed-pip
  - python3-foxglove-sdk-pip
  - python3-mcap-pip
  - python3-mcap-ros2-support-pip
  - python3-numba-pip
  - python3-pyarrow-pip
  - python3-zstandard
  - python3-zstandard-pip
ros_packages:
  - ament_index_python
  - builtin_interfaces
  - control_msgs
  - diagnostic_msgs
  - launch
  - launch_ros
  - lifecycle_msgs
  - rcl_interfaces
  - rclpy
  - rosgraph_msgs
  - sensor_msgs
  - std_msgs
  - trajectory_msgs
