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
