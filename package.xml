<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>irl_msd_ros</name>
  <version>0.1.0</version>
  <description>Online intention inference for robot arms by IRL-MSD (inverse reinforcement
    learning by matching state distributions), with a MaxCausalEnt-IRL baseline.</description>
  <maintainer email="irl-msd-ros@users.noreply.github.com">irl_msd_ros authors</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- rosdep resolves python3-numba on Debian; on Ubuntu its key lists only bionic and
       focal, so on noble (Jazzy) install it with `sudo apt install python3-numba` or
       `pip install numba` (README, "Real ROS 2 installation"). -->
  <exec_depend>python3-numba</exec_depend>
  <!-- mcap (bag I/O) has no rosdep key: `pip install mcap` (README). -->

  <test_depend>ament_copyright</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-matplotlib</test_depend>
  <test_depend>ros2cli</test_depend>
  <test_depend>ros2launch</test_depend>
  <test_depend>launch_ros</test_depend>
  <!-- rosbags and mcap-ros2-support (independent bag readers the tests compare with)
       have no rosdep keys: `pip install rosbags mcap-ros2-support`. -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
