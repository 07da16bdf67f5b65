# A truck carriage measured at an inspection station.
# Station frame: x along the lane in the direction of travel, y left, z up, origin on the
# ground at the lane centre abreast of the sensors.

std_msgs/Header header            # stamp: pass time (sensor time); frame_id: station
uint32 track_id                   # track id of the vehicle
float32 length                    # m, carriage outer length
float32 width                     # m, carriage outer width
float32 height                    # m, top of the carriage walls above the ground
float32 floor_height              # m, carriage underside above the ground
geometry_msgs/Point rear_corner   # m, station frame: right-rear top corner at the pass time
float32[] tie_bars_x              # m, each tie bar's distance from the rear edge, sorted
float32 hausdorff                 # m, Hausdorff distance of the points to the fitted model
float32 mae                       # m, mean absolute distance of the points to the fitted model
bool needs_review                 # true when hausdorff is over the review threshold
string[] oversize                 # dimensions over a limit ("width", ...), see alarms
OversizeAlarm[] alarms            # each limit exceeded, with measured value and limit
