# ingest: sources, sensor extrinsics and replay pacing.
/**:
  ros__parameters:
    # KIND:LOCATION each: bag:PATH[#TOPIC], pcap:PATH, velodyne_udp:HOST:PORT,
    # livox_udp:HOST:PORT, topic:NAME (a driver's sensor_msgs/PointCloud2).
    sources: ["topic:/points"]
    # T_road_sensor per sensor, [x y z roll pitch yaw] in m and rad, 6 values each;
    # [0.0] = auto-calibrate one sensor from the ground plane (RANSAC); several sensors
    # read from bags: each from the /tf_static in its bag (the tree root is the road frame).
    extrinsics: [0.0]
    time_offsets_s: [0.0]      # s added to each sensor's stamps; [0.0] = none
    velodyne_model: ""         # VLP-32C, VLP-16, HDL-32E; "" = from the packets' factory byte
    rate: 1.0                  # replay: 1.0 = recorded rate; 0.0 = as fast as the graph keeps up
    max_in_flight: 2           # rate 0.0: frames ahead of the consumer's acknowledgements
    # replay: wait for this many subscribers of /lidar_fhwa/points (rate 0.0: and for one
    # that acknowledges frames) and of /lidar_fhwa/ingest/status before the first frame
    required_subscribers: 0
    required_status_subscribers: 0
    merge_window_s: 0.05       # several sensors: frames this close in time are merged
    min_points: 1              # frames with fewer points are dropped and counted
    frame_id: road
    status_period_s: 1.0
