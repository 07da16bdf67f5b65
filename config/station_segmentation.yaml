# The segmentation at the two-Livox HAP truck inspection station (launch_scripts/station.yaml):
# what differs from config/segmentation.yaml. A file of its own with the wildcard section, as
# every node's: a node-named section would miss the workers of `--reconstruction-workers`
# and win over command-line parameters. Station frame: x along the lane in the direction
# of travel, y left, z up, origin on the ground at the lane centre abreast of the sensors.
/**:
  ros__parameters:
    sensor_model: HAP                # background cells over the HAP's elevation bands
    # The HAP's non-repeating pattern fills its cells over seconds, not one sweep: a cell not
    # yet seen would make its first points foreground.
    warmup_frames: 40
    frame_id: station
