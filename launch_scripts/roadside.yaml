description: Live roadside sensor (a driver's PointCloud2, or Velodyne / Livox UDP).
nodes:
  - name: ingest
    entry: lidar_fhwa.nodes.ingest
    params: [config/ingest.yaml]
  - name: recorder
    entry: lidar_fhwa.nodes.recorder
    params: [config/recorder.yaml]
