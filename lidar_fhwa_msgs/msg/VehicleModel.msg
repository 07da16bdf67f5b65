# One vehicle's frames registered into one dense model.
# Vehicle frame: x along the vehicle (front positive), y left, z up from the ground; origin on
# the ground below the model's centre.

std_msgs/Header header            # stamp: pass time (sensor time); frame_id: vehicle
uint32 track_id                   # track id of the observation it was built from
sensor_msgs/PointCloud2 cloud     # merged points, vehicle frame, m
builtin_interfaces/Time[] frame_stamps     # sensor time of each frame used, oldest first
geometry_msgs/Pose[] frame_poses  # per frame used: T_vehicle_road, the pose that maps that
                                  # frame's road-frame points into the vehicle frame
uint32 frames_used                # frames registered into the model
uint32 frames_dropped             # frames left out (too few points, none handed on by
                                  # tracking, failed registration)
float32 fitness                   # 0..1, mean over pose-graph edges of the inlier fraction
float32 rmse                      # m, mean over pose-graph edges of the inlier RMSE
float32[] edge_fitness            # 0..1, per pose-graph edge (adjacent frames, in order)
float32[] edge_rmse               # m, per pose-graph edge
float32 length                    # m, model extent along vehicle x
float32 width                     # m, model extent along vehicle y
float32 height                    # m, top of the model above the ground
float32[] lower_profile           # the lower-profile feature, front to rear, in [-1, 1]
float32 lower_profile_step        # m, spacing of lower_profile samples along vehicle x
geometry_msgs/Vector3 velocity    # m/s, road frame: mean velocity over the pass
builtin_interfaces/Time pass_time # sensor time the vehicle's centre crossed road x = 0
int8 direction                    # +1 or -1 along road x
float32 lateral_offset            # m, mean road-frame y of the vehicle's centre
