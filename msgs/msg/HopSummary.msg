# Summary of one completed hop (touchdown to the next touchdown), published on /hop_summary
# once the hop's stance phase has ended.

# Stamp: the liftoff time that closed this hop's stance phase.
std_msgs/Header header

# Index of the hop (1 for the first touchdown).
uint32 hop_index

# Touchdown and liftoff times of this hop's stance phase.
builtin_interfaces/Time touchdown_stamp
builtin_interfaces/Time liftoff_stamp

# Stance duration (liftoff - touchdown), in s.
float64 stance_duration

# Flight duration before this touchdown (previous liftoff to this touchdown), in s; NaN for the
# first hop.
float64 flight_duration

# Hip height above the ground at the apex of the flight before this touchdown, in m.
float64 apex_height

# Forward speed of the hip along the boom circle at touchdown and at liftoff, in m/s.
float64 touchdown_speed
float64 liftoff_speed

# Mean forward speed over the hop cycle (distance / cycle time), in m/s; NaN for the first hop
# and for a hop completed in the same simulator step as the one before it (no time between).
float64 mean_speed

# Peak normal ground reaction force during stance, in N; NaN when unknown.
float64 peak_normal_force

# Electrical energy drawn by both motors over the hop cycle, in J; NaN when unknown.
float64 electrical_energy
