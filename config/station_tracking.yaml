# The tracking at the two-Livox HAP truck inspection station (launch_scripts/station.yaml):
# what differs from config/tracking.yaml. A file of its own with the wildcard section, as
# every node's: a node-named section would miss the workers of `--reconstruction-workers`
# and win over command-line parameters. Station frame: x along the lane in the direction
# of travel, y left, z up, origin on the ground at the lane centre abreast of the sensors.
/**:
  ros__parameters:
    frame_id: station
    roi_y_m: [-4.0, 4.0]             # the lane and its kerbs: not the booth or the far wall
    # The lower sensor beside the lane (station_ingest.yaml's extrinsics), not the origin at
    # the lane's centre: from there both sides of a truck looked near, and a box truck took
    # clutter on the far kerb 3.5 m ahead of it for a piece of it (README, Inspection station).
    sensor_xy_m: [0.0, -3.0]
    # The object-type network learnt roadside VLP-32C views; an inspection lane carries
    # trucks only, so every track goes on.
    object_type_model: ""
    # A truck longer than the view, pulling away from a stop: beyond the frames that showed
    # it whole, its centres carried on frame by frame, not by one line, which took the front
    # that the view's edge cut for its front (README, Inspection station).
    carry_centres: true
    cloud_frames: 15                 # station_reconstruction.yaml's max_frames: a truck that
                                     # stood 7.5 s was 230 frames, 14 M points
