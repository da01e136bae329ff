# HOPPY controller parameters for fast running (1.2 m/s and up), a ROS 2 parameter file:
#   hoppy run --speed 1.4 --controller-params-file hoppy_controller_node/config/high_speed.yaml
#   hoppy sim --controller hopping --speed 1.4 --controller-params hoppy_controller_node/config/high_speed.yaml
#   hoppy_controller_node --ros-args --params-file hoppy_controller_node/config/high_speed.yaml
# Found by examples/search.rs --robust (both fidelity modes, 0.6/1.0/1.4 m/s; a 10 % higher
# peak limit and +-1.5 N s kicks at 1.4 m/s must leave it at speed 3.5 s later). Measured: 1.22-1.24 m/s for a
# 1.4 m/s command (the defaults: 1.07), 0.6 and 1.0 m/s within 1 %. Not as robust as the
# defaults: it does not recover from the dropouts and vertical kicks at 1 m/s that they recover
# from, and after a backward kick at 1.4 m/s in reference mode its hip sinks below the floor
# (contact is at the toe only) before the gait comes back (README).
# Only the values that differ from the defaults are here.
/**:
  ros__parameters:
    kp_flight: 1635.0
    kd_flight: 11.53
    raibert_gain: 0.0409
    raibert_error_gain: 0.00096
    foot_height: -0.2165
    swing_lift: 0.00639
    retraction: 0.8296
    retraction_overrun: 0.1427
    swing_feedforward: 0.211
    foot_offset: -0.015
    stance_time: 0.0869
    vertical_peak: 102.4
    vertical_profile: [0.4057, 2.564, 0.428]
    horizontal_profile: [0.3943, 2.946, -0.3103]
    horizontal_peak_per_speed: 25.82
    speed_gain: 5.5
    horizontal_peak_limit: 60.0
    kp_stance: 0.0339
    kd_stance: 0.0793
    q_stance: [1.591, -1.639]
    blend_time: 0.0064
    max_leg_length: 0.2325
    min_stance_time: 0.06
