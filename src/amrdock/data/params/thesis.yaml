# The localization parameters of the thesis (sections 4.3.2 and 4.3.5), names and
# values as printed there. They are also amrdock's defaults: loading this file gives
# the same objects as loading no file (tests/localization/test_loc_params.py).
# amrdock's extensions keep their own defaults here (neo_localization2_node:
# decorrelation_length_m: 0.3, max_points: 300, weak_constraints: false, ...; amcl:
# field_interpolation: false).
amcl:
  ros__parameters:
    use_sim_time: true
    alpha1: 0.2
    alpha2: 0.2
    alpha3: 0.2
    alpha4: 0.2
    alpha5: 0.2
    base_frame_id: "base_footprint"
    beam_skip_distance: 0.5
    beam_skip_error_threshold: 0.9
    beam_skip_threshold: 0.3
    do_beamskip: false
    global_frame_id: "map"
    lambda_short: 0.1
    laser_likelihood_max_dist: 2.0
    laser_max_range: 20.0
    laser_min_range: 0.75
    laser_model_type: "likelihood_field"
    max_beams: 60
    max_particles: 2000
    min_particles: 500
    odom_frame_id: "odom"
    pf_err: 0.05
    pf_z: 0.99
    recovery_alpha_fast: 0.0
    recovery_alpha_slow: 0.0
    resample_interval: 1
    robot_model_type: "nav2_amcl::OmniMotionModel"
    save_pose_rate: 0.5
    sigma_hit: 0.2
    tf_broadcast: true
    transform_tolerance: 1.0
    update_min_a: 0.2
    update_min_d: 0.25
    z_hit: 0.5
    z_max: 0.05
    z_rand: 0.5
    z_short: 0.05
    scan_topic: scan
    pointcloud_topic: cloud
    set_initial_pose: true

neo_localization2_node:
  ros__parameters:
    base_frame: "base_footprint"
    odom_frame: "odom"
    update_gain: 0.5
    confidence_gain: 0.01
    sample_rate: 10
    loc_update_time: 100
    map_update_rate: 0.5
    map_size: 1000
    map_downscale: 0
    num_smooth: 5
    min_score: 0.2
    odometry_std_xy: 0.01
    odometry_std_yaw: 0.01
    min_sample_std_xy: 0.025
    min_sample_std_yaw: 0.025
    max_sample_std_xy: 0.5
    max_sample_std_yaw: 0.5
    constrain_threshold: 0.1
    constrain_threshold_yaw: 0.2
    min_points: 20
    solver_gain: 0.1
    solver_damping: 1000.0
    solver_iterations: 20
    transform_timeout: 0.2
    broadcast_tf: true
    scan_topic: scan
    initialpose: initialpose
    map_tile: map_tile
    map_pose: map_pose
    particle_cloud: cloud
    amcl_pose: amcl_pose
