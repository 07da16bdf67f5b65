# All frames of one finished track: the input of reconstruction.

std_msgs/Header header            # stamp: sensor time of the track's last frame; frame_id: road
uint32 track_id                   # track id, unique within a run
DetectedObject[] detections       # one per frame the track was matched in, oldest first:
                                  # stamp (header), box and points (cloud), road frame;
                                  # points only in the frames spread over the dense ones
                                  # that reconstruction registers (tracking's cloud_frames),
                                  # the other clouds empty
geometry_msgs/Vector3 velocity    # m/s, road frame: the tracker's mean velocity over the track
builtin_interfaces/Time pass_time # sensor time the box centre crossed road x = 0
int8 direction                    # +1 or -1: direction of travel along road x
float32 lateral_offset            # m, mean road-frame y of the box centre
float32 pass_speed                # m/s, spot speed along road x at pass_time (line fit of the
                                  # box centre over the frames within 1 s of it)
geometry_msgs/Point[] centres     # m, road frame: the centre of the tracker's full box at each
                                  # detection (z 0); how the vehicle moved, stops included
