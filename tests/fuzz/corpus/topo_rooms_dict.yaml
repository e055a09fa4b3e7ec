map: ../../data/topology/hub.yaml
rooms: {}
