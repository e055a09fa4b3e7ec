"""A second furnished house, kept back from tuning: the perception figures on it are the held-back figures.

Every default of the perception pipeline was tried on the demo house
(:func:`tsm_kg.sim.layouts.demo_house`). :func:`apartment` is a different
home, laid out and furnished apart from it and never used to choose a
parameter: its rooms have other sizes and proportions (a long hall, a
narrow study, a square kitchen-diner), its furniture other arrangements
(pieces in the middle of a room, against every wall, stacked), and a few
classes the demo house lacks in that room (a desk in the bedroom, chairs
in the study, a monitor, a plate). Plan view, metres (y up)::

    7.0 +---------+------------+-------+
        | room_4  | room_5     d4      |
        | bedroom | living     |room_6 +----------+ 5.0
    3.8 +---d2----+------d5----+-study-+          |
        |            room_2 hallway    d6 room_3  |
    2.4 +--d1---+----------------------+ kitchen  |
        |room_1 |                      |          |
        | bath  |                      |          |
    0.0 +-------+                      +----------+
        0      3.2      4.2    9.2    11.5        16

The rooms form a tree (five doors), so routes are unique.

Examples
--------
>>> house = apartment()
>>> [r.label for r in house.rooms]
['bathroom_1', 'hallway_1', 'kitchen_1', 'bedroom_1', 'living_room_1', 'study_1']
>>> len(house.furniture)
45
"""

from __future__ import annotations

from tsm_kg.sim.house import House, HouseDoor, HouseRoom, Rect
from tsm_kg.sim.layouts import _Furnisher

__all__ = ["apartment"]


def apartment() -> House:
    """The held-back house: six rooms, five doors, 45 pieces of furniture."""
    rooms = (
        HouseRoom("room_1", "bathroom_1", (Rect(0, 0, 3.2, 2.4),), (1.6, 1.2)),
        HouseRoom("room_2", "hallway_1", (Rect(0, 2.4, 11.5, 3.8),), (5.0, 3.1)),
        HouseRoom("room_3", "kitchen_1", (Rect(11.5, 0.0, 16.0, 5.0),), (13.8, 2.0)),
        HouseRoom("room_4", "bedroom_1", (Rect(0, 3.8, 4.2, 7.0),), (2.2, 5.0)),
        HouseRoom("room_5", "living_room_1", (Rect(4.2, 3.8, 9.2, 7.0),), (6.2, 5.2)),
        HouseRoom("room_6", "study_1", (Rect(9.2, 3.8, 11.5, 7.0),), (10.4, 5.8)),
    )
    doors = (
        HouseDoor("door_1", (1.0, 2.4), (1.9, 2.4), ("room_1", "room_2")),
        HouseDoor("door_2", (2.6, 3.8), (3.5, 3.8), ("room_2", "room_4")),
        HouseDoor("door_4", (9.2, 4.4), (9.2, 5.3), ("room_5", "room_6")),
        HouseDoor("door_5", (6.8, 3.8), (7.8, 3.8), ("room_2", "room_5")),
        HouseDoor("door_6", (11.5, 2.7), (11.5, 3.6), ("room_2", "room_3")),
    )
    f = _Furnisher()
    # room_1 bathroom: a sink on a cabinet, a towel shelf, a bin
    vanity = f.add("cabinet", "room_1", 0.5, 1.2, (0.5, 0.9, 0.8))
    f.add("sink", "room_1", 0.5, 1.2, (0.45, 0.5, 0.15), on=vanity)
    f.add("shelf", "room_1", 2.9, 0.6, (0.4, 0.8, 1.4))
    f.add("trash_can", "room_1", 2.8, 1.9, (0.3, 0.3, 0.45))
    f.add("plant", "room_1", 0.35, 0.3, (0.3, 0.3, 0.7))
    # room_2 hallway: a bench, a shoe cabinet with a vase, a plant, a coat stand (lamp-sized)
    f.add("bench", "room_2", 3.0, 2.75, (1.2, 0.45, 0.45))
    shoe = f.add("cabinet", "room_2", 6.0, 3.55, (1.0, 0.4, 0.9))
    f.add("vase", "room_2", 6.2, 3.55, (0.15, 0.15, 0.35), on=shoe)
    f.add("plant", "room_2", 10.0, 2.65, (0.4, 0.4, 1.2))  # clear of door_6's way in
    f.add("lamp", "room_2", 0.4, 3.1, (0.3, 0.3, 1.7))
    # room_3 kitchen-diner: an island in the middle, a round of chairs at a table, appliances on the walls
    island = f.add("counter", "room_3", 13.2, 2.0, (1.8, 0.9, 0.9))
    f.add("bowl", "room_3", 13.0, 2.0, (0.25, 0.25, 0.1), on=island)
    f.add("cup", "room_3", 13.6, 2.2, (0.08, 0.08, 0.1), on=island)
    f.add("refrigerator", "room_3", 15.6, 4.5, (0.7, 0.7, 1.9))
    f.add("oven", "room_3", 15.6, 3.4, (0.6, 0.65, 0.9))
    f.add("microwave", "room_3", 15.6, 2.5, (0.5, 0.4, 0.3))
    f.add("kitchen_cabinet", "room_3", 14.6, 0.35, (1.8, 0.6, 0.9))
    dining = f.add("table", "room_3", 12.8, 4.2, (1.2, 0.8, 0.75))
    f.add("plate", "room_3", 12.6, 4.2, (0.25, 0.25, 0.03), on=dining)
    for x, y in ((12.2, 4.2), (13.4, 4.2)):
        f.add("chair", "room_3", x, y, (0.45, 0.45, 0.9))
    f.add("trash_can", "room_3", 11.9, 0.4, (0.35, 0.35, 0.6))
    # room_4 bedroom: the bed in the middle of the north wall, a desk in the corner, a wardrobe by the door
    bed = f.add("bed", "room_4", 2.1, 6.0, (1.6, 1.9, 0.5))
    f.add("pillow", "room_4", 1.8, 6.7, (0.5, 0.3, 0.15), on=bed)
    f.add("pillow", "room_4", 2.4, 6.7, (0.5, 0.3, 0.15), on=bed)
    stand = f.add("nightstand", "room_4", 0.5, 6.7, (0.45, 0.4, 0.5))
    f.add("lamp", "room_4", 0.5, 6.7, (0.25, 0.25, 0.4), on=stand)
    f.add("wardrobe", "room_4", 3.85, 4.6, (0.6, 1.3, 2.0))
    desk = f.add("desk", "room_4", 0.45, 4.5, (0.7, 1.1, 0.75))
    f.add("laptop", "room_4", 0.45, 4.5, (0.3, 0.35, 0.03), on=desk)
    f.add("chair", "room_4", 1.05, 4.5, (0.45, 0.45, 0.9))
    # room_5 living room: a sofa facing a tv, an armchair, a coffee table with books, a bookshelf
    # the sofa stands west of door_5 (x 6.8-7.8 on the hallway wall): once it stood across it, and no
    # robot could drive in
    f.add("sofa", "room_5", 5.7, 4.3, (2.0, 0.85, 0.8))
    coffee = f.add("coffee_table", "room_5", 5.9, 5.3, (1.0, 0.55, 0.4))
    f.add("book", "room_5", 5.7, 5.3, (0.22, 0.16, 0.05), on=coffee)
    f.add("cup", "room_5", 6.2, 5.3, (0.08, 0.08, 0.1), on=coffee)
    stand_2 = f.add("tv_stand", "room_5", 6.5, 6.75, (1.5, 0.4, 0.5))
    f.add("tv", "room_5", 6.5, 6.8, (1.2, 0.1, 0.7), on=stand_2)
    f.add("armchair", "room_5", 8.5, 5.6, (0.85, 0.85, 0.9))
    f.add("bookshelf", "room_5", 4.45, 4.6, (0.4, 1.4, 1.9))
    f.add("lamp", "room_5", 8.8, 6.6, (0.35, 0.35, 1.6))
    # room_6 study: a desk with a monitor and a chair, shelves, a second chair by the window
    desk_2 = f.add("desk", "room_6", 10.4, 6.6, (1.4, 0.7, 0.75))
    f.add("monitor", "room_6", 10.4, 6.75, (0.55, 0.15, 0.4), on=desk_2)
    f.add("chair", "room_6", 10.4, 6.0, (0.45, 0.45, 0.9))
    f.add("bookshelf", "room_6", 11.2, 4.6, (0.45, 1.2, 1.9))
    f.add("chair", "room_6", 10.5, 4.25, (0.45, 0.45, 0.9))  # clear of door_4's way in
    return House(name="apartment", rooms=rooms, doors=doors, furniture=tuple(f.pieces))
