topology: explore_topology.yaml
exploration:
  video: video_intrinsics
  log: log_good.csv
  robot_speed: 0.2
  log_interval: 1.0
detector: scannet-labels
