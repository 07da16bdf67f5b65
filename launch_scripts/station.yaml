description: Live truck inspection station (two Livox HAP, livox_ros_driver2 PointCloud2).
nodes:
  - name: ingest
    entry: lidar_fhwa.nodes.ingest
    params: [config/ingest.yaml, config/station_ingest.yaml]
  - name: segmentation
    entry: lidar_fhwa.nodes.segmentation
    params: [config/segmentation.yaml, config/station_segmentation.yaml]
  - name: tracking
    entry: lidar_fhwa.nodes.tracking
    params: [config/tracking.yaml, config/station_tracking.yaml]
  - name: reconstruction
    entry: lidar_fhwa.nodes.reconstruction
    params: [config/reconstruction.yaml, config/station_reconstruction.yaml]
    stop_timeout_s: 300
  - name: inspection
    entry: lidar_fhwa.nodes.inspection
    params: [config/inspection.yaml, config/station_inspection.yaml]
  - name: recorder
    entry: lidar_fhwa.nodes.recorder
    params: [config/recorder.yaml]
