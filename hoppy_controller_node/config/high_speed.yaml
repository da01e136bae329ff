# HOPPY controller parameters for fast running (1.2 m/s and up), a ROS 2 parameter file:
#   hoppy run --speed 1.4 --controller-params-file hoppy_controller_node/config/high_speed.yaml
#   hoppy sim --controller hopping --speed 1.4 --controller-params hoppy_controller_node/config/high_speed.yaml
#   hoppy_controller_node --ros-args --params-file hoppy_controller_node/config/high_speed.yaml
# Found by examples/search.rs --battery (session 24; both fidelity modes: tracking at 0.6, 1.0
# and 1.4 m/s, the peak limit +-10 %, rounded values, no gantry encoders, no measured
# velocities, and kicks at eight phases of a hop and a dropout at 1.4 m/s, tests/common/battery.rs).
# Measured in process, from rest, hops after 5 s of 12 s: 1.4 m/s -> 1.266 (reference, -9.6 %)
# and 1.294 m/s (physical, -7.6 %); 0.6 and 1.0 within 1.1 %. At 1.4 m/s physical mode
# recovers from 63 of 66 kicks and dropouts (two sets of phases), reference mode from 39:
# after 15 it falls, after 12 it stays on a slower gait (~1.07 m/s). Reference mode without
# gantry encoders runs 1.235 m/s (-11.8 %). The defaults are more robust at 1.0 m/s; this is a
# file to load for fast running (README of hoppy_controller_node).
# `examples/check_params.rs` prints all of it: cargo run --release -p hoppy_controller_node
#   --example check_params -- hoppy_controller_node/config/high_speed.yaml
# Only the values that differ from the defaults are here.
/**:
  ros__parameters:
    kp_flight: 2011.07
    kd_flight: 5.47372
    raibert_gain: 0.0242919
    raibert_error_gain: 0.0485631
    foot_height: -0.248639
    swing_lift: 0.0234826
    retraction: 1.02684
    retraction_vertical: 0.564977
    retraction_overrun: 0.161766
    swing_feedforward: 0.199801
    stance_time: 0.0796924
    vertical_peak: 99.1932
    horizontal_peak_per_speed: 31.697
    horizontal_peak_limit: 66.6044
    speed_gain: 7.27686
    kp_stance: 0.0313536
    kd_stance: 0.147303
    max_leg_length: 0.223608
    blend_time: 0.0019481
    liftoff_retraction: 0.0538188
    foot_offset: -0.0239175
    min_stance_time: 0.0488828
    speed_reset_error: 0.221202
    speed_ramp: 0.914175
    vertical_profile: [2.05299, 1.80413, 0.526873]
    horizontal_profile: [1.08291, 2.11793, 0.0720237]
    q_stance: [1.39049, -1.68095]
