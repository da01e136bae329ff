<?xml version="1.0"?>
<!--
  HOPPY on ROS 2: a source of the robot's state, the hopping controller, and optionally a
  bag recorder.

  The controller only talks through topics (/joint_states, /contact, /cmd_speed in,
  /motor_voltage out), so the same controller runs against the simulator or the robot; the
  swap is the `source` argument:

      ros2 launch hoppy_description hoppy.launch.xml source:=hardware port:=/dev/ttyACM0
      hoppy launch hoppy source:=hardware port:=/dev/ttyACM0

  sim.launch.xml and hardware.launch.xml are this file with `source` fixed. Every process has
  on_exit="shutdown": when one ends (the simulator after hops:=N, or a crash), the launch
  stops the others, under `ros2 launch` and `hoppy launch` alike.
-->
<launch>
  <arg name="source" default="sim" description="Where the robot's state comes from: sim (hoppy_sim_node) or hardware (hoppy_driver_node)">
    <choice value="sim"/>
    <choice value="hardware"/>
  </arg>
  <arg name="speed" default="1.0" description="Forward speed the controller regulates to (m/s)"/>
  <arg name="use_sim_time" default="$(equals $(var source) sim)" description="The controller follows /clock (default: true with the simulator, false on the robot)"/>
  <arg name="params_file" default="" description="ROS 2 parameter file (YAML) given to every node, empty for none; the launch arguments above and below override it"/>
  <arg name="record" default="false" description="Record every topic to a rosbag2 bag (hoppy record)"/>
  <arg name="bag" default="" description="Bag directory with record:=true (empty: hoppy record's default name)"/>
  <!-- Simulator only. -->
  <arg name="hops" default="0" description="sim: stop after this many hops (0: no limit)"/>
  <arg name="duration" default="0.0" description="sim: stop after this many seconds of simulated time (0: no limit)"/>
  <arg name="mode" default="reference" description="sim: fidelity, reference (the original simulator's model) or physical (quantised encoders, contact sensor, motor model)">
    <choice value="reference"/>
    <choice value="physical"/>
  </arg>
  <arg name="stepping" default="lockstep" description="sim: lockstep (each step waits for its command; as fast as possible) or realtime (1 kHz on the wall clock)">
    <choice value="lockstep"/>
    <choice value="realtime"/>
  </arg>
  <arg name="spin_wait" default="auto" description="sim and controller: busy-poll (yielding) for the other node's reply up to this long before blocking (s); auto: 0.0003 in lockstep with the simulator (about twice the loop rate on a VM), else 0"/>
  <!-- Robot only. -->
  <arg name="port" default="/dev/ttyACM0" description="hardware: serial port of the microcontroller"/>
  <arg name="fake_mcu" default="false" description="hardware: start a simulated microcontroller (hoppy fake-mcu) on a pseudo-terminal linked at `port`"/>

  <!-- "Is it empty?" is written $(equals x$(var ...) x): in ROS 2 launch an empty quoted
       argument of $(equals) compares as the text "[]", so comparing with an empty quoted
       string is never true. -->
  <set_parameters_from_file filename="$(var params_file)" unless="$(equals x$(var params_file) x)"/>

  <let name="spin_wait_s" value="$(var spin_wait)"/>
  <let name="spin_wait_s" value="0.0" if="$(equals $(var spin_wait) auto)"/>
  <let name="spin_wait_s" value="0.0003"
       if="$(and $(equals $(var spin_wait) auto) $(equals $(var source)-$(var stepping) sim-lockstep))"/>

  <!-- The recorder takes the 1 kHz topics through the source's recording tap (a Unix socket;
       the simulator or driver connects when the recorder listens) instead of being one more
       DDS reader of every sample, which delays the loop (measured, README). -->
  <let name="record_tap" value=""/>
  <let name="record_tap" value="$(env XDG_RUNTIME_DIR /tmp)/hoppy_record_tap_$(env ROS_DOMAIN_ID 0).sock"
       if="$(var record)"/>

  <!-- The recorder first, so that it is subscribed when the nodes start publishing. -->
  <executable cmd="$(exec-in-pkg hoppy hoppy_cli) record -a --tap=$(var record_tap)" name="hoppy_record" output="screen" on_exit="shutdown"
              if="$(and $(var record) $(equals x$(var bag) x))"/>
  <executable cmd="$(exec-in-pkg hoppy hoppy_cli) record -o $(var bag) -a --tap=$(var record_tap)" name="hoppy_record" output="screen" on_exit="shutdown"
              if="$(and $(var record) $(not-equals x$(var bag) x))"/>

  <node pkg="hoppy_sim_node" exec="hoppy_sim_node" name="hoppy_sim" output="screen" on_exit="shutdown"
        if="$(equals $(var source) sim)">
    <param name="mode" value="$(var mode)" type="str"/>
    <param name="stepping" value="$(var stepping)" type="str"/>
    <param name="hops" value="$(var hops)" type="int"/>
    <param name="duration" value="$(var duration)" type="float"/>
    <param name="tap_socket" value="$(var record_tap)" type="str"/>
    <param name="spin_wait" value="$(var spin_wait_s)" type="float"/>
  </node>

  <executable cmd="$(exec-in-pkg hoppy hoppy_cli) fake-mcu --link $(var port)" name="hoppy_fake_mcu" output="screen" on_exit="shutdown"
              if="$(and $(equals $(var source) hardware) $(var fake_mcu))"/>
  <node pkg="hoppy_driver_node" exec="hoppy_driver_node" name="hoppy_driver" output="screen" on_exit="shutdown"
        if="$(equals $(var source) hardware)">
    <param name="port" value="$(var port)" type="str"/>
    <param name="tap_socket" value="$(var record_tap)" type="str"/>
  </node>

  <node pkg="hoppy_controller_node" exec="hoppy_controller_node" name="hoppy_controller" output="screen" on_exit="shutdown">
    <param name="speed" value="$(var speed)" type="float"/>
    <param name="use_sim_time" value="$(var use_sim_time)" type="bool"/>
    <param name="spin_wait" value="$(var spin_wait_s)" type="float"/>
  </node>
</launch>
