"""Words for things: synonyms of object labels, and the names of household things a map may lack.

Two tables, both plain data:

- :data:`SYNONYMS`: groups of words that name one kind of object. A word of a
  group matches whichever member of the group the map uses as a label
  ("fridge" finds ``refrigerator``).
- :data:`THINGS`: names of things found in homes. A word here that is no
  label of the map (nor a synonym of one) names something the map lacks:
  "which rooms have a computer" is answered "I know of no computer", never
  with the nearest label in its place. Words that are in neither table are
  unfamiliar, and only those may be matched to a label by meaning.

:data:`SEATS` are the labels a person sits on ("how many people can sit at the
table" counts them around the table).
"""

from __future__ import annotations

#: Groups of words that name the same kind of object.
SYNONYMS: tuple[tuple[str, ...], ...] = (
    ("refrigerator", "fridge", "freezer", "fridge freezer"),
    ("sofa", "couch", "settee"),
    ("tv", "television", "telly", "tv set", "television set", "tele"),
    ("nightstand", "night stand", "bedside table", "nightstand table", "night table", "bedside cabinet"),
    ("wardrobe", "closet", "armoire", "clothes cupboard"),
    ("cabinet", "cupboard"),
    ("kitchen cabinet", "kitchen cupboard"),
    ("trash can", "trash bin", "bin", "garbage can", "garbage bin", "wastebasket", "waste bin", "dustbin",
     "rubbish bin", "trash"),
    ("bookshelf", "bookcase", "book shelf", "bookshelves"),
    ("shelf", "shelves", "rack"),
    ("oven", "stove", "cooker", "range"),
    ("microwave", "microwave oven"),
    ("toilet", "loo", "wc", "lavatory"),
    ("bathtub", "bath tub", "tub", "bath"),
    ("plant", "potted plant", "houseplant", "house plant", "flower pot", "pot plant", "plants"),
    ("armchair", "arm chair", "easy chair"),
    ("coffee table", "tea table", "cocktail table"),
    ("tv stand", "tv cabinet", "tv table", "media console", "tv unit", "tv bench", "tv console",
     "entertainment center", "entertainment unit"),
    ("counter", "countertop", "worktop", "kitchen counter"),
    ("desk", "writing desk"),
    ("lamp", "light", "table lamp", "floor lamp", "reading lamp"),
    ("picture", "painting", "photo", "poster", "artwork"),
    ("monitor", "screen", "computer screen", "display"),
    ("laptop", "notebook computer"),
    ("pillow", "cushion"),
    ("rug", "carpet", "mat"),
    ("curtain", "curtains", "drape", "drapes"),
    ("cup", "mug"),
    ("bed", "double bed", "single bed"),
    ("dresser", "chest of drawers"),
    ("sink", "basin", "washbasin"),
)

#: Things found in homes: a word here that the map does not hold is something the map lacks.
THINGS: frozenset[str] = frozenset(
    """
    table chair sofa couch bed lamp tv television cup mug glass book plant flower shelf bookshelf desk
    nightstand wardrobe closet sink refrigerator fridge oven stove microwave counter cabinet cupboard pillow
    cushion laptop computer pc vase bowl plate armchair coffee table tv stand dresser trash can bin bench rug
    carpet mirror clock picture painting curtain toilet bathtub shower monitor keyboard mouse box piano guitar
    bicycle bike car printer phone telephone radio speaker stool drawer door window fan heater radiator
    dishwasher washing machine dryer kettle toaster blender freezer iron ironing board vacuum cleaner broom
    bucket towel blanket duvet quilt sheet mattress crib cradle highchair table lamp candle umbrella coat
    jacket shoe shoes boots hat bag backpack suitcase wallet keys key remote remote control charger cable
    camera tablet ipad console game bottle jar pan pot spoon fork knife chopsticks napkin tray basket
    hamper laundry basket trash toothbrush toothpaste soap shampoo bath mat plunger scale wine fruit apple
    banana bread food water milk coffee tea coffee machine espresso machine fireplace chimney aquarium
    fish tank cat dog bird cage sewing machine treadmill dumbbell yoga mat tent ladder toolbox drill
    hammer screwdriver paint poster frame photo album newspaper magazine notebook pen pencil paper
    calendar whiteboard blackboard projector screen stereo record player headphones microphone desk lamp
    bunk bed sofa bed futon ottoman footstool pouf bean bag recliner rocking chair hammock swing
    barbecue grill lawn mower hose watering can wheelbarrow
    """.split()
) | frozenset(
    (
        "coffee table", "tv stand", "trash can", "washing machine", "ironing board", "vacuum cleaner",
        "table lamp", "remote control", "laundry basket", "bath mat", "coffee machine", "espresso machine",
        "fish tank", "sewing machine", "yoga mat", "record player", "desk lamp", "bunk bed", "sofa bed",
        "bean bag", "rocking chair", "lawn mower", "watering can", "kitchen cabinet", "dining table",
        "night stand", "chest of drawers", "potted plant", "wine glass", "cutting board", "soap dispenser",
        "paper towel", "toilet paper", "shower curtain", "hair dryer", "alarm clock", "picture frame",
    )
)

#: Labels a person sits on.
SEATS: tuple[str, ...] = ("chair", "sofa", "armchair", "bench", "stool", "couch", "seat", "ottoman")

#: Words that mean any object ("how many things are in the kitchen").
ANY_OBJECT = frozenset("object objects thing things item items furniture stuff everything".split())


def synonym_table() -> dict[str, tuple[str, ...]]:
    """Each word of :data:`SYNONYMS` -> the other words of its group."""
    table: dict[str, tuple[str, ...]] = {}
    for group in SYNONYMS:
        for word in group:
            table[word] = table.get(word, ()) + tuple(w for w in group if w != word)
    return table
