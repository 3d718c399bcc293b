<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf_core</name>
  <version>0.1.0</version>
  <description>ROS-free core of the terrain-following controller (Lu and Pierson 1995): aircraft model, terrain, reference trajectory, predictive control, simulation, metrics and plots.</description>
  <maintainer email="tf-maintainers@example.com">Terrain-following project maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rasterio</exec_depend>
  <exec_depend>python3-pyproj</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- pip only (no rosdep key), required in setup.py: pyarrow and dask.distributed (tf-campaign),
       optuna (tf-tune), casadi (the NMPC peer) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
