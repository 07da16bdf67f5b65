# One tracked object's state at one frame.

uint8 STATE_TENTATIVE = 0         # seen, not yet confirmed
uint8 STATE_CONFIRMED = 1         # matched in enough frames to be a real object
uint8 STATE_LOST = 2              # not matched in the latest frames, still predicted
uint8 STATE_FINISHED = 3          # left the scene or lost for too long; an observation follows

std_msgs/Header header            # stamp: sensor time of the frame; frame_id: road
uint32 id                         # track id, unique within a run
uint8 state                       # one of STATE_*
geometry_msgs/Point position      # m, road frame: filtered box centre
geometry_msgs/Vector3 velocity    # m/s, road frame: filtered velocity
float32 length                    # m, box extent along heading
float32 width                     # m, box extent across heading
float32 height                    # m, top of the box above the ground
float32 heading                   # rad, yaw from road x, counter-clockwise
uint32 age_frames                 # frames since the track was born
uint32 hits                       # frames with a matched detection
uint32 missed_frames              # consecutive frames without a matched detection
