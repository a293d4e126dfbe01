# amrdock's localization parameters for the amr-v1 robot: the thesis's values
# (thesis.yaml, the defaults) except for AMCL's motion and sensor model, which are
# matched to the robot (amrdock.localization.params.TUNED_AMCL_OVERRIDES explains each
# value; `amrdock bench localization` measures both sets and the ablation of each half).
amcl:
  ros__parameters:
    # odometry noise as variance per squared motion (nav2): sqrt(2e-4) = 1.4 % of the motion
    alpha1: 0.0002
    alpha2: 0.0002
    alpha3: 0.0002
    alpha4: 0.0002
    alpha5: 0.0002
    # product of beam likelihoods, sigma_hit at the map resolution, sub-cell distance field
    laser_model_type: "likelihood_field_prob"
    sigma_hit: 0.05
    z_hit: 0.9
    z_rand: 0.1
    field_interpolation: true
# navigation: keep the planned path clear of the protective fields' side margin where there is room
global_costmap:
  ros__parameters:
    footprint_padding: 0.18  # > the protective stop field's margin (safety.stop_margin_m 0.15)
    inflation_layer:
      inflation_radius: 1.2
      cost_scaling_factor: 3.0
    obstacle_layer:  # plan around what the lidars see well ahead (nav2: 2.5 / 3.0 m)
      obstacle_max_range: 5.0
      raytrace_max_range: 6.0
local_costmap:
  ros__parameters:
    footprint_padding: 0.18
planner_server:
  ros__parameters:
    cost_travel_multiplier: 3.0
controller_server:
  ros__parameters:
    AmrdockFollowPath:
      yaw_blend_dist: 2.0  # turn to the goal's heading while braking (m of path)
      # stop on the goal within 3 mm / 0.1 deg of what localization believes, so that the true
      # error (adding the scan matcher's ~0.5 cm at the staging pose) stays within 1 cm
      xy_goal_tolerance: 0.003
      yaw_goal_tolerance: 0.0017
# the localization health monitor: stop and relocalize when the scan matcher is lost
# (on for the robot's stack; the thesis set keeps it off, as the thesis had none)
localization_monitor:
  ros__parameters:
    enabled: true
docking_server:
  ros__parameters:
    amrdock:
      # the realistic base (scenario noise.base): 30 ms command latency + 50 ms motor lag + ~30 ms
      # chassis response; chosen on bench docking seeds 100-109 (0.08, the default, overshoots by
      # up to 1.5 mm there). The default stays matched to the ideal plant.
      delay_compensation: 0.11
