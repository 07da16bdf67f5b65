"""The algorithms of lidar_fhwa: numpy in, numpy out; never imports rclpy or message types."""
