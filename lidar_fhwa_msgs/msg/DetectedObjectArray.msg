# Every object found in one frame.

std_msgs/Header header            # stamp: sensor time of the frame; frame_id: road
uint32 foreground_points          # points left after background subtraction
DetectedObject[] objects
