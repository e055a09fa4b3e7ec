topology: explore_topology.yaml
rooms: {}
detector: scannet-labels
