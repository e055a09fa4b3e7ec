topology: explore_topology.yaml
exploration:
  video: video
  log: log_nul.csv
  robot_speed: 0.2
  log_interval: 1.0
detector: scannet-labels
