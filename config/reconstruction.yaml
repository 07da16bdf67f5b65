# reconstruction: one finished vehicle's frames into one model (lidar_fhwa/core/reconstruction.py).
# Every field of ReconstructionConfig is a parameter of the same name, a nested config's under
# its own (registration.fine.tolerance); one left out here keeps the core's default
# (registration.*.sigma_init_m: unset, from the clouds).
/**:
  ros__parameters:
    min_peak_share: 0.2              # frames with fewer points than this share of the densest
                                     # frame are left out (the source paper's 20 %)
    min_frame_points: 10             # ... and frames with fewer points than this
    outlier_neighbours: 50           # statistical outlier removal: neighbours per point
    outlier_std_ratio: 2.0           # ... and its threshold in standard deviations
    voxel_m: 0.01                    # voxel of the merged model [m]
    final_std_ratio: 4.0             # the merged model's outlier test (2.0 took the wheel
                                     # bottoms); length and width use outlier_std_ratio
    wheel_zone_m: 1.2                # points below this [m] that a frame's outlier test
                                     # dropped still go into the model: the wheels
    max_frames: 30                   # frames used at most, spread over the pass
    # The pose graph, tuned on simulated passes (README, benchmarks/reconstruction.py):
    prior_speed_sigma_mps: 3.0       # velocity prior: speed spread between two frames
    prior_accel_sigma_mps2: 1.0      # smooth-motion prior: carries the speed past flat sides
    prior_lateral_sigma_m: 0.05      # sideways drift between two frames [m]
    prior_height_sigma_m: 0.005      # rise or fall between two frames [m]
    prior_yaw_sigma_deg: 0.2         # turn between two frames beyond the tracked path's [deg]
    robust_scale: 3.0                # Cauchy scale of the edge errors [sigmas]
    # Registration (pairwise FilterReg, coarse to fine) keeps the core's defaults; a nested
    # setting goes under its own name:
    # registration: {fine_voxel_m: 0.1, fine: {max_correspondence_m: 0.3}}
    workers: 1                       # several nodes side by side: each builds the tracks
    worker_index: 0                  # whose id modulo workers is its worker_index
    frame_id: vehicle                # frame of the model's cloud on /lidar_fhwa/vehicles/model
    status_period_s: 1.0
    drain_s: 1.0                     # on stop: build what arrives until none has for this long
