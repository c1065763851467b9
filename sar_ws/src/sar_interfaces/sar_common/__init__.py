"""Shared helper for every SAR package.

Pure modules (no rclpy; safe in algorithm cores and their unit tests):
  grid        -- occupancy values <-> probability / log-odds, cell <-> world coordinates
  validation  -- checks for incoming grids and scans (GridValidationError, ScanValidationError)
  map_io      -- ROS map_server PGM + YAML files (load_map, save_map, MapFileError)
  params      -- ROS 2 YAML parameter files (load_parameter_file, ParameterFileError)
  domain      -- a free ROS domain per run and its isolation environment (loopback UDP
                 profile, no Fast DDS shared memory): set before rclpy starts

ROS modules (import rclpy / message packages):
  qos         -- the project's QoS profiles
  messages    -- OccupancyGrid / LaserScan <-> numpy, the one conversion point
  ros_utils   -- spin_until and other executor helpers
"""
