# Motor voltage command for the actuated joints, published on /motor_voltage by the controller.
# The simulator and the hardware driver apply it (zero-order hold) until the next command.

# Stamp: the time of the joint-state sample this command was computed from (lockstep key).
std_msgs/Header header

# Joint names, e.g. ["hip_joint", "knee_joint"]; same length as volts.
string[] name

# Voltage at each motor's terminals, in V, positive drives the joint in its positive direction.
float64[] volts
