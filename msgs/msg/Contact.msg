# Foot contact state of the HOPPY leg, published on /contact by the simulator and the driver
# at the joint-state rate (1 kHz), and on every touchdown or liftoff.

# Values of `event`.
uint8 EVENT_NONE=0
uint8 EVENT_TOUCHDOWN=1
uint8 EVENT_LIFTOFF=2

# Values of `source`.
uint8 SOURCE_UNKNOWN=0
uint8 SOURCE_SIMULATED=1
uint8 SOURCE_FOOT_SWITCH=2
uint8 SOURCE_ESTIMATED=3

# Stamp of the sample the contact state belongs to; frame_id is the foot frame ("toe").
std_msgs/Header header

# True while the toe is on the ground.
bool in_contact

# Normal (vertical) ground reaction force on the toe, in N; NaN when unknown (foot switch only).
float64 normal_force

# EVENT_TOUCHDOWN or EVENT_LIFTOFF on the first sample after the transition, else EVENT_NONE.
uint8 event

# Index of the current hop: incremented at each touchdown, 0 before the first one.
uint32 hop_index

# Where the contact state comes from (SOURCE_*).
uint8 source
