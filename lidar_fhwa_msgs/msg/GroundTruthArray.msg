# Ground truth of one simulated frame.

std_msgs/Header header            # stamp: the frame's stamp on /points; frame_id: road
GroundTruthVehicle[] vehicles
