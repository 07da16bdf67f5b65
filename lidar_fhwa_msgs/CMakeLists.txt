cmake_minimum_required(VERSION 3.8)
project(lidar_fhwa_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/DetectedObject.msg"
  "msg/DetectedObjectArray.msg"
  "msg/Track.msg"
  "msg/TrackArray.msg"
  "msg/VehicleObservation.msg"
  "msg/VehicleModel.msg"
  "msg/VehicleClassification.msg"
  "msg/OversizeAlarm.msg"
  "msg/CarriageInspection.msg"
  "msg/GroundTruthVehicle.msg"
  "msg/GroundTruthArray.msg"
  "msg/StreamStatus.msg"
  DEPENDENCIES builtin_interfaces geometry_msgs sensor_msgs std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
