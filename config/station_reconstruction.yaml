# The reconstruction at the two-Livox HAP truck inspection station (launch_scripts/station.yaml):
# what differs from config/reconstruction.yaml. A file of its own with the wildcard section, as
# every node's: a node-named section would miss the workers of `--reconstruction-workers`
# and win over command-line parameters. Station frame: x along the lane in the direction
# of travel, y left, z up, origin on the ground at the lane centre abreast of the sensors.
/**:
  ros__parameters:
    # The dual-HAP frames are dense and the trucks crawl: fewer frames, a finer voxel, and
    # registrations that see the edges (lidar_fhwa.sim.inspection_passes.STATION_RECONSTRUCTION
    # is the same; README, Inspection station).
    max_frames: 15
    voxel_m: 0.02
    max_source_points: 3000
    reverse_check_m: 0.1             # each registration run both ways: a box side's slide
    reskew_mps: 0.05                 # a second de-skewing pass from 0.05 m/s off the tracker
    centre_sigma_m: 0.1              # the tracker's box centres smoothed: a truck longer than
                                     # the view has its centre placed from whichever end shows
    prior_accel_sigma_mps2: 0.1      # trucks crawl through steadily: one registration a wall's
                                     # thickness off bends the pass no more than its neighbours allow
    registration: {fine_voxel_m: 0.04}
