description: Replay an inspection-station bag (both sensors' topics) and record every carriage.
nodes:
  - name: ingest
    entry: lidar_fhwa.nodes.ingest
    params: [config/ingest.yaml, config/station_ingest.yaml, config/replay_graph.yaml]
    source: true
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
