<?xml version="1.0"?>
<!-- The live graph of irl_msd.launch.py, in XML (same arguments):
     ros2 launch irl_msd_ros irl_msd.launch.xml namespace:=arm1 bag:=/path/to/bag -->
<launch>
  <arg name="namespace" default="" description="Namespace of every node and topic"/>
  <arg name="task_file" default=""
       description="Task file for the demonstrator, inference and controller ('' = the built-in task)"/>
  <arg name="params_file" default="$(find-pkg-share irl_msd_ros)/config/irl_msd.yaml"
       description="Parameter file of the nodes"/>
  <arg name="bag" default=""
       description="A bag to replay instead of running the demonstrator ('' = demonstrator)"/>
  <arg name="record" default="false" description="Record the graph with the recorder node"/>
  <arg name="output" default=""
       description="Bag directory of the recording ('' = irl_msd_&lt;time&gt; in the working directory)"/>
  <arg name="rviz" default="false" description="Start RViz with the goal markers (needs rviz2)"/>
  <arg name="demonstrations_durability" default="transient_local"
       description="Durability the inference node requests: transient_local receives what the demonstrator published before discovery matched them; volatile also accepts volatile publishers (ros2 topic pub)"/>

  <group>
    <push-ros-namespace namespace="$(var namespace)"/>
    <node pkg="irl_msd_ros" exec="demonstrator" name="demonstrator"
          unless="$(eval &quot;'$(var bag)' != ''&quot;)">
      <param from="$(var params_file)"/>
      <param name="task_file" value="$(var task_file)"/>
    </node>
    <!-- a bag stores absolute names: play its /demonstrations into the namespace; wait
         for the inference node, which may come up after a short bag has played (the
         recorder, with record:=true, subscribes too: it must not start the playback) -->
    <node pkg="irl_msd_ros" exec="player" name="player" if="$(eval &quot;'$(var bag)' != ''&quot;)">
      <param from="$(var params_file)"/>
      <param name="bag" value="$(var bag)"/>
      <param name="topics" value="['/demonstrations']"/>
      <param name="wait_for_subscribers" value="true"/>
      <param name="wait_for_nodes" value="['inference']"/>
      <remap from="/demonstrations" to="demonstrations"/>
    </node>
    <node pkg="irl_msd_ros" exec="inference" name="inference">
      <param from="$(var params_file)"/>
      <param name="task_file" value="$(var task_file)"/>
      <param name="demonstrations_durability" value="$(var demonstrations_durability)"/>
    </node>
    <node pkg="irl_msd_ros" exec="controller" name="controller">
      <param from="$(var params_file)"/>
      <param name="task_file" value="$(var task_file)"/>
    </node>
    <node pkg="irl_msd_ros" exec="recorder" name="recorder" if="$(var record)">
      <param from="$(var params_file)"/>
      <param name="output" value="$(var output)"/>
    </node>
    <node pkg="rviz2" exec="rviz2" name="rviz2" if="$(var rviz)"
          args="-d $(find-pkg-share irl_msd_ros)/rviz/irl_msd.rviz"/>
  </group>
</launch>
