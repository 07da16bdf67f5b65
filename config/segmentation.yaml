# segmentation: background subtraction, clustering, box fitting (lidar_fhwa/core).
/**:
  ros__parameters:
    sensor_model: VLP-32C            # scan surface of the background cells: VLP-32C, VLP-16, HAP
    clustering_method: adaptive_dbscan   # dbscan | adaptive_dbscan | optics
    box_method: l_shape              # l_shape | min_area
    warmup_frames: 10                # frames an empty background learns before detecting
    background_path: ""              # a site's saved background (npz); "" = learn from this run
    save_background_path: ""         # where to save the background on stop; "" = don't
    extrinsics: [0.0]                # T_road_sensor [x y z roll pitch yaw]; [0.0] = from ingest
    frame_id: road
    status_period_s: 1.0
