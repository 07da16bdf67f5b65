# Every live track at one frame.

std_msgs/Header header            # stamp: sensor time of the frame; frame_id: road
Track[] tracks
