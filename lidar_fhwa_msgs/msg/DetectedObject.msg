# One object that segmentation cut out of one frame.
# Road frame (REP-103): x along the direction of travel, y left, z up, origin on the ground
# below the sensor.

std_msgs/Header header            # stamp: sensor time of the frame; frame_id: road
uint32 index                      # index of this object within its frame's DetectedObjectArray
geometry_msgs/Point center        # m, road frame: centre of the fitted box (z: half its height)
float32 length                    # m, box extent along its heading
float32 width                     # m, box extent across its heading
float32 height                    # m, top of the box above the ground (z = 0)
float32 heading                   # rad, yaw of the box's long axis from road x, counter-clockwise
uint32 point_count                # points in cloud
sensor_msgs/PointCloud2 cloud     # the object's points, road frame
