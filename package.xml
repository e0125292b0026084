<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tdc_control</name>
  <version>0.1.0</version>
  <description>
    Time-delay control (TDC) for robot joints: TDCIM, its exactly equivalent discrete iPID,
    the low-pass-filtered TDC with state feedback, plain TDC and an LQR-with-integral baseline;
    a plant simulator (1-DOF arm with stick-slip friction, DSP-driven azimuth stage, n-DOF
    arms); rosbag2-compatible MCAP recording and replay.
  </description>
  <maintainer email="tdc_control@example.com">tdc_control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <!-- ros2 launch tdc_control tdc_loop.launch.py / tdc_controller.launch.py (launch/) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- keys ending in -pip and python3-zstandard: rosdep/tdc_control.yaml (see README) -->
  <exec_depend>python3-control-pip</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <!-- CDR (de)serialisation of offline-written bags and bag analysis -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- Optional: the core (laws, loop, nodes, bags) runs without the next three, and a feature
       that needs one says so in one line (tdc_control/optional.py; pip extras mujoco, fast,
       view). package.xml has no optional dependency, so they stay exec_depends: rosdep
       install gives a ROS user every feature; a minimal install skips them with rosdep's
       skip-keys option (README, "Optional dependencies"). -->
  <!-- the mujoco plant model (the other plants work without it) -->
  <exec_depend>python3-mujoco-pip</exec_depend>
  <!-- the live view (tdc view): Foxglove's SDK from PyPI (foxglove-sdk); no upstream rosdep
       key yet, the project's rosdep file maps this one to pip -->
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <!-- the compiled sub-step loop of the 1-DOF arm plant, which steps in Python without it
       (numba from PyPI: upstream's python3-numba has no Ubuntu noble rule) -->
  <exec_depend>python3-numba-pip</exec_depend>
  <!-- progress bars of the long commands on a terminal -->
  <exec_depend>python3-tqdm</exec_depend>
  <!-- tdc campaign: the Dask distributed engine and the parquet results table (from PyPI:
       the distributions' dask/pyarrow packages lag the pinned versions) -->
  <exec_depend>python3-dask-distributed-pip</exec_depend>
  <exec_depend>python3-pyarrow-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-mcap-ros2-support-pip</test_depend>
  <!-- the tests' Foxglove WebSocket client -->
  <test_depend>python3-websockets</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
