# The two-Livox HAP truck inspection station (launch_scripts/station.yaml): what differs from
# the roadside graph (ingest's part in config/station_ingest.yaml). Station frame: x along the lane in the direction of travel, y left,
# z up, origin on the ground at the lane centre abreast of the sensors.
segmentation:
  ros__parameters:
    sensor_model: HAP                # background cells over the HAP's elevation bands
    # The HAP's non-repeating pattern fills its cells over seconds, not one sweep: a cell not
    # yet seen would make its first points foreground.
    warmup_frames: 40
    frame_id: station
tracking:
  ros__parameters:
    frame_id: station
    roi_y_m: [-4.0, 4.0]             # the lane and its kerbs: not the booth or the far wall
    # The object-type network learnt roadside VLP-32C views; an inspection lane carries
    # trucks only, so every track goes on.
    object_type_model: ""
reconstruction:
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
    registration: {fine_voxel_m: 0.04}
inspection:
  ros__parameters:
    frame_id: station
    sensor_y_m: -3.5                 # both sensors stand on the lane's right
