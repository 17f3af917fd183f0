<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>spacecraft_nodes</name>
  <version>0.1.0</version>
  <description>
    ROS 2 testbed for a spacecraft attitude loop closed over an emulated radio link:
    fault and cyber-attack injection, detection (UIO, secure state estimation, nonlinear
    encoding with Chua circuits) and recorded rosbag2 runs.
  </description>
  <maintainer email="spacecraft-nodes@example.org">spacecraft_nodes developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every module the package imports at run time (tests/ros/test_package_manifest.py checks
       it against the source); the versions are pinned in requirements.txt (PyPI wheels of
       ROS 2 Kilted).  The ROS packages by their names, the Python ones by their rosdep keys;
       rosbags, mcap and cryptography's pinned versions come from PyPI (the -pip keys). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pydantic</exec_depend>
  <exec_depend>python3-cryptography</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
