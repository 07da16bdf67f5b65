# The FHWA-CA class and axle measurements of one vehicle.

uint8 CLASS_UNKNOWN = 0           # fhwa_class when no class could be given

std_msgs/Header header            # stamp: pass time (sensor time); frame_id: road
uint32 track_id                   # track id of the vehicle
uint8 fhwa_class                  # FHWA-CA class 1..14, or CLASS_UNKNOWN
float32[14] class_scores          # 0..1, score of class i + 1 at index i; sums to 1
string method                     # what decided the class: "rules", "dnn" or "fused"
uint8 axle_count                  # axles detected; 0 when none could be
float32[] axle_positions          # m, vehicle frame x of each axle, front to rear
float32[] axle_spacings           # m, centre to centre, front to rear (axle_count - 1 values)
bool[] dual_tires                 # per axle: dual tires seen
float32 speed                     # m/s, mean over the pass
int8 direction                    # +1 or -1 along road x
uint8 lane                        # lane number from the sensor outward, 1-based; 0 unknown
float32 lateral_offset            # m, mean road-frame y of the vehicle's centre
builtin_interfaces/Time pass_time # sensor time the vehicle's centre crossed road x = 0
float32 length                    # m
float32 width                     # m
float32 height                    # m, above the ground
