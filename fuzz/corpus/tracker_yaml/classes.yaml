vehicle:    {sigma_a_mps2: 2.0, birth_vel_sd_mps: 8.0, p_detect: 0.9, meas_sd_m: 0.2}
pedestrian: {sigma_a_mps2: 1.0, birth_vel_sd_mps: 1.5}
cyclist:
  sigma_a_mps2: 1.5
  clutter_per_m2: 0.001
  max_components: 100
