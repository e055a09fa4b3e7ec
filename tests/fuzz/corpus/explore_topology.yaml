map: ../../data/topology/hub.yaml
door_point_spacing: 0.15
rooms:
  - {id: room_a, label: kitchen_1, position: [0.55, 0.55]}
  - {id: room_b, label: corridor_1, position: [1.55, 1.55]}
  - {id: room_c, label: living_room_1, position: [1.55, 0.55]}
  - {id: room_d, label: bedroom_1, position: [2.55, 0.55]}
doors:
  - {id: door_1, a: [1.05, 0.4], b: [1.05, 0.7]}
  - {id: door_2, a: [1.3, 1.05], b: [1.6, 1.05], rooms: [room_c, room_b]}
  - {id: door_3, a: [1.7, 1.05], b: [2.0, 1.05]}
  - {id: door_4, a: [2.4, 1.05], b: [2.7, 1.05]}
