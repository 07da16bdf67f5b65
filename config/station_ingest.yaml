# ingest at the two-Livox inspection station (launch_scripts/station.yaml). A file of its own
# with the wildcard section, so that a replay's command-line sources override it (a
# node-named section would win over them).
/**:
  ros__parameters:
    # livox_ros_driver2's PointCloud2 (x, y, z, intensity, tag, line, float64 timestamp)
    sources: ["topic:/livox/upper", "topic:/livox/lower"]
    # T_station_sensor [x y z roll pitch yaw] per sensor (m, rad): the upper 6 m up on the
    # right, 3.5 m from the lane centre, tilted 45 deg down; the lower 0.5 m up, 3 m out,
    # tilted 10 deg up; both looking across the lane (+y). Check them with
    # `./lidar-fhwa calibrate-station`. A replayed bag's /tf_static replaces them. Live,
    # `extrinsics:=[0.0]` takes them from /tf_static (the station frame to each cloud's
    # frame_id), and frames wait for it, each a counted drop.
    extrinsics: [0.0, -3.5, 6.0, 0.0, 0.785398, 1.570796,
                 0.0, -3.0, 0.5, 0.0, -0.174533, 1.570796]
    frame_id: station
