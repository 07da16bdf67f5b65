# inspection: a truck's carriage measured from its vehicle model (lidar_fhwa/core/inspection.py).
# Every field of InspectionConfig is a parameter of the same name; one left out here keeps the
# core's default. limit_profiles names the profiles of size_limits_file that raise oversize
# alarms (lidar_fhwa/core/size_limits.py), alarm_margin_m the measurement's margin of error.
/**:
  ros__parameters:
    voxel_m: 0.03                    # the model thinned to one point a voxel first [m]
    dust_neighbours: 8               # dust-adaptive outlier removal: neighbours per point
    dust_mad_ratio: 4.0              # ... robust deviations (1.4826 MAD) above the median
                                     # mean neighbour distance a point may lie
    side_band_m: [1.5, 2.4]          # heights where only side walls stand (cab, carriage) [m]
    side_depth_m: 0.25               # points this far inside the widest point are the side [m]
    cab_gap_m: 0.06                  # a sparse run this long in the side band: behind the cab
    gap_density: 0.3                 # ... of bins under this share of the median bin's points
    min_cab_m: 1.0                   # ... searched from this far behind the front (the cab)
    max_cab_m: 6.0                   # ... back to this far (sleeper cab and its gap) [m]
    bin_m: 0.02                      # bins of the gap search [m]
    min_length_m: 2.0                # a shorter carriage is none (a car) [m]
    min_points: 500                  # fewest model points worth measuring
    icp_threshold_share: 0.1         # ICP's first distance threshold: 0.1 x nominal length
    icp_min_threshold_m: 0.05        # ... shrinking to 3 x RMS error, not below this [m]
    side_weight: 1.2                 # ICP surface weights: side walls (the paper's 1.2)
    top_weight: 1.5                  # ... top (1.5); the ends weigh 1
    icp_max_iterations: 100          # ICP stops after 100 iterations ...
    icp_tolerance_m: 0.0001          # ... or when its RMS error changes less than this [m]
    ransac_iterations: 200           # RANSAC hypotheses from the top-corner key points
    ransac_inlier_m: 0.05            # a top point this close to the outline is an inlier [m]
    keypoint_candidates: 20          # data points tried for each top corner
    mls_radius_m: 0.06               # moving least squares: Gaussian neighbourhood radius [m]
    min_floor_height_m: 0.5          # the floor's underside is higher (side skirts hang lower)
    roof_share: 0.5                  # a top interior covered over this share is a roof ...
    open_inside_m2: 0.5              # ... unless this much of the inside shows below it [m^2]
    tie_bar_depth_m: 0.2             # tie bars lie this deep under the walls' top [m]
    tie_bar_max_width_m: 0.15        # a slender cluster's 5-95 % spread along x and z [m]
    tie_bar_min_span: 0.6            # ... spanning this share of the inner width
    tie_bar_max_components: 12       # most x components of the second mixture (by BIC)
    tie_bar_merge_m: 0.2             # components closer than this: one cluster (a bar's faces)
    tie_bar_max_alignment: 0.81      # a component whose normals align this well is cargo
    review_hausdorff_m: 0.5          # review when the Hausdorff distance exceeds this (paper)
    review_mae_m: 0.1                # ... or the mean absolute error this [m]
    review_disagreement_m: 0.05      # ... or two estimates of the rear edge differ more [m]
    review_width_m: [2.3, 2.7]       # ... or the width is outside this range [m]: a truck
                                     # is 2.44-2.6 m wide by law
    review_motion_m: 0.05            # ... or the model's frames stray this far from driving
                                     # at constant acceleration [m]: one slid along a flat side
    seed: 0                          # RANSAC and EM seed: the same model, the same result
    # Oversize alarms:
    size_limits_file: ""             # "" = the shipped config/size_limits.yaml
    limit_profiles: [us_federal, california]
    sensor_y_m: 0.0                  # road y of the sensors: 0 at a roadside pole, -3.5 at the station
    alarm_margin_m: 0.05             # an alarm when measured - margin > limit
    pictures_dir: ""                 # "" = none; else each carriage drawn there, track_<id>.png
