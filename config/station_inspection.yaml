# The inspection at the two-Livox HAP truck inspection station (launch_scripts/station.yaml):
# what differs from config/inspection.yaml. A file of its own with the wildcard section, as
# every node's: a node-named section would miss the workers of `--reconstruction-workers`
# and win over command-line parameters. Station frame: x along the lane in the direction
# of travel, y left, z up, origin on the ground at the lane centre abreast of the sensors.
/**:
  ros__parameters:
    frame_id: station
    sensor_y_m: -3.5                 # both sensors stand on the lane's right
