# tracking: SORT on the objects of each frame (lidar_fhwa/core/tracking.py).
/**:
  ros__parameters:
    min_hits: 3                      # matched frames that confirm a track
    max_missed_frames: 10            # frames a confirmed track coasts in plain view
    roi_x_m: [-100.0, 100.0]         # region of interest, road frame; tracks leaving it finish
    roi_y_m: [-50.0, 50.0]
    sensor_xy_m: [0.0, 0.0]          # where the sensor stands (its shadows, the side it sees)
    carry_centres: false             # beyond the whole-vehicle frames, one line places the
                                     # centres (the station carries them on frame by frame)
    cloud_frames: 30                 # an observation carries the points of this many frames,
                                     # spread over its dense ones (every box and centre
                                     # still): reconstruction's max_frames, which registers
                                     # no more. 0: every frame's
    frame_id: road
    status_period_s: 1.0
    # Object type of each finished track by PointNet (lidar_fhwa/core/object_type.py): a
    # cyclist, pedestrian or other clutter is left out of the vehicle stream and counted.
    object_type_model: shipped       # shipped = models/object_type.safetensors; "" = keep all
    object_type:
      frames: 5                      # the track's densest frames scored; their mean decides
      min_non_vehicle_score: 0.8     # left out only when the non-vehicle types score this
      max_non_vehicle_speed_mps: 12.0    # faster tracks are vehicles whatever it says
