"""Write ``relation_prior.json``: the default relation prior of SDR, written by hand.

Run ``python -m tsm_kg.perception.data.make_relation_prior`` to rebuild it.

Visual Genome cannot be downloaded on the machine this project was built
on, so the default prior is *not* counted from it. It encodes, for common
indoor class pairs, which predicates a person expects and where the two
boxes' centres lie relative to each other (``d_pixel``: centre distance over
the union-box diagonal, see :func:`tsm_kg.perception.prior.pixel_distance`):

- a small object *on* a support (cup on table): the small box sits inside
  the top half of the support's box, d about 0.30;
- two pieces of furniture *next to* each other: boxes side by side, d about 0.45;
- a thing *in* a container (book in bookshelf): centres close, d about 0.15;
- a picture *above* a bed or sofa: one box over the other, d about 0.50;
- *near*: loosely related, d about 0.50 with a wide spread.

The shares ``p`` are round figures for the same expectations. Replace the
file with one counted from data with ``tsm-kg priors --vg DIR -o prior.json``.
"""

from __future__ import annotations


from tsm_kg.perception.prior import PredicateStats, RelationPrior, save_prior
from tsm_kg.resources import package_file

ON = ("on", 0.30, 0.12)
NEXT_TO = ("next_to", 0.45, 0.12)
IN = ("in", 0.15, 0.10)
ABOVE = ("above", 0.50, 0.12)
UNDER = ("under", 0.30, 0.12)
NEAR = ("near", 0.50, 0.20)

SMALL = ["cup", "bottle", "book", "lamp", "laptop", "monitor", "keyboard", "tv", "plant", "box", "bag",
         "clock", "vase", "bowl", "plate", "telephone", "remote", "towel", "backpack", "paper"]  # fmt: skip
SUPPORTS = ["table", "desk", "counter", "kitchen counter", "nightstand", "shelf", "cabinet", "dresser",
            "tv stand", "coffee table", "dining table", "end table"]  # fmt: skip
SEATS = ["chair", "office chair", "armchair", "stool"]
BIG = ["bed", "sofa", "couch", "desk", "table", "dresser", "wardrobe", "bookshelf", "refrigerator", "cabinet"]


def _pair(*entries: tuple[tuple[str, float, float], float]) -> dict[str, PredicateStats]:
    return {name: PredicateStats(p, mu, sigma, 0) for (name, mu, sigma), p in entries}


def build() -> RelationPrior:
    """The hand-written default prior."""
    pairs: dict[tuple[str, str], dict[str, PredicateStats]] = {}
    for small in SMALL:
        for support in SUPPORTS:
            pairs[(small, support)] = _pair((ON, 0.75), (NEAR, 0.15), (NEXT_TO, 0.10))
            pairs[(support, small)] = _pair((UNDER, 0.60), (NEAR, 0.40))
    for soft in ("pillow", "blanket", "towel", "bag", "backpack", "book", "laptop"):
        for big in ("bed", "sofa", "couch", "armchair"):
            pairs[(soft, big)] = _pair((ON, 0.80), (NEAR, 0.20))
    for thing in ("book", "box", "plant", "vase", "clock"):
        pairs[(thing, "bookshelf")] = _pair((IN, 0.55), (ON, 0.45))
    for food in ("bottle", "box", "bowl", "plate"):
        pairs[(food, "refrigerator")] = _pair((IN, 0.70), (ON, 0.30))
    for seat in SEATS:
        for table in ("table", "desk", "dining table", "coffee table", "kitchen counter", "counter"):
            pairs[(seat, table)] = _pair((NEXT_TO, 0.60), (NEAR, 0.30), (UNDER, 0.10))
            pairs[(table, seat)] = _pair((NEXT_TO, 0.65), (NEAR, 0.35))
    for picture in ("picture", "mirror", "whiteboard", "window", "curtain"):
        for big in ("bed", "sofa", "couch", "desk", "table", "dresser", "sink", "toilet"):
            pairs[(picture, big)] = _pair((ABOVE, 0.65), (NEAR, 0.35))
    for a in BIG:
        for b in BIG:
            if a != b:
                pairs.setdefault((a, b), _pair((NEXT_TO, 0.60), (NEAR, 0.40)))
    pairs[("nightstand", "bed")] = _pair((NEXT_TO, 0.80), (NEAR, 0.20))
    pairs[("toilet", "sink")] = _pair((NEXT_TO, 0.60), (NEAR, 0.40))
    pairs[("sink", "counter")] = _pair((IN, 0.55), (ON, 0.45))
    pairs[("sink", "kitchen counter")] = _pair((IN, 0.55), (ON, 0.45))
    pairs[("rug", "floor")] = _pair((ON, 1.0))
    for furniture in ("table", "coffee table", "sofa", "bed", "chair"):
        pairs[(furniture, "rug")] = _pair((ON, 0.85), (NEAR, 0.15))
    return RelationPrior(pairs, "hand-written default for indoor classes (tsm_kg/perception/data/make_relation_prior.py)")


if __name__ == "__main__":
    save_prior(build(), package_file("relation_prior.json", must_exist=False))
