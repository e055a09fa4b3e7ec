"""Visual Genome in its public JSON format, the VG150 split's vocabulary, and a synthetic VG-format set.

A Visual Genome folder holds (Krishna et al. 2017, release 1.2 layout)::

    image_data.json      [{"image_id": 1, "url": ".../VG_100K/1.jpg", "width": 800, "height": 600, ...}, ...]
    objects.json         [{"image_id": 1, "objects": [{"object_id": 5, "x":, "y":, "w":, "h":,
                                                      "names": ["shirt"], "synsets": ["shirt.n.01"]}, ...]}, ...]
    relationships.json   [{"image_id": 1, "relationships": [{"relationship_id": 9, "predicate": "ON",
                           "subject": {"object_id": 5, "x":, ..., "name": "shirt"}, "object": {...}}, ...]}, ...]
    images/ (or VG_100K/, VG_100K_2/)   <image_id>.jpg

Quirks of the public files this reader accepts: ``image_id`` or ``id`` for
images and ``object_id`` or ``id`` for objects; ``names`` (a list, first
name used) or ``name``; ``synsets`` may be absent or empty; relationship
subjects and objects repeat their box and name and may reference an object
missing from ``objects.json`` (their own box is then used); predicates and
names vary in case and spacing ("ON", "On Top Of").

Vocabulary. Objects and predicates of a folder are those of its
``objects.txt`` / ``predicates.txt`` when present, else VG150: the 150
object and 50 predicate classes of the split of Xu et al. (CVPR 2017,
"Scene Graph Generation by Iterative Message Passing"), used by most later
work (Neural Motifs, Factorizable Net's VG-MSDN is a different split). The
lists in ``tsm_kg/sgg/data/vg150_*.txt`` are written from that split's
published ``VG-SGG-dicts.json`` label sets (``idx_to_label`` /
``idx_to_predicate``, in their alphabetical order). Names and predicates are
normalised (:func:`normalize_name`) and mapped through a small alias table
(plural and compound forms) before lookup; what still matches no class is
dropped, and so are relations whose ends were dropped.

Examples
--------
>>> vocab = Vocabulary.vg150()
>>> len(vocab.objects), len(vocab.predicates)
(150, 50)
>>> vocab.object_index("Men"), vocab.object_index("jeans"), vocab.object_index("white shirt")
(79, 67, 111)
>>> vocab.predicate_index("On Top Of"), vocab.predicate_index("unknown verb")
(31, None)
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from tsm_kg.errors import FormatError, VGFormatError

__all__ = [
    "VGFormatError",
    "Vocabulary",
    "ImageAnnotation",
    "normalize_name",
    "load_visual_genome",
    "object_name",
    "read_relationships",
    "VGRelationship",
    "make_synthetic_vg",
    "SYNTHETIC_OBJECTS",
    "SYNTHETIC_PREDICATES",
]


_OBJECT_ALIASES = {
    "jeans": "jean", "pants": "pant", "shorts": "short", "leaves": "leaf", "t-shirt": "shirt", "tshirt": "shirt",
    "t shirt": "shirt", "bicycle": "bike", "motorbike": "motorcycle", "aeroplane": "airplane", "cellphone": "phone",
    "cell phone": "phone", "mobile phone": "phone", "tv": "screen", "television": "screen", "monitor": "screen",
    "sofa": "seat", "couch": "seat", "children": "child", "kids": "kid", "women": "woman", "ladies": "lady",
    "persons": "person", "shelves": "shelf", "glasses": "glass", "racquet": "racket", "skis": "ski",
    "sneakers": "sneaker", "shoes": "shoe", "boots": "boot", "socks": "sock", "gloves": "glove",
}  # fmt: skip
_PREDICATE_ALIASES = {
    "on top of": "on", "sitting in": "in", "inside": "in", "inside of": "in", "next to": "near",
    "beside": "near", "by": "near", "underneath": "under", "below": "under", "beneath": "under",
    "wearing a": "wearing", "has a": "has", "have": "has", "holds": "holding", "riding on": "riding",
    "on side of": "on", "on front of": "in front of", "is on": "on", "are on": "on", "is in": "in",
}  # fmt: skip
_ARTICLES = {"a", "an", "the"}


def normalize_name(text: str) -> str:
    """Lower case, punctuation except ``-`` to spaces, single spaces, leading/trailing articles removed.

    >>> normalize_name("  The  Red-Shirt. "), normalize_name("ON"), normalize_name("wearing a")
    ('red-shirt', 'on', 'wearing')
    """
    words = re.sub(r"[^\w\s-]", " ", str(text).lower()).split()
    while words and words[0] in _ARTICLES:
        words.pop(0)
    while words and words[-1] in _ARTICLES:
        words.pop()
    return " ".join(words)


def _read_lines(text: str, where: str) -> list[str]:
    names = [ln.strip() for ln in text.splitlines() if ln.strip()]
    if not names or len(set(names)) != len(names):
        raise VGFormatError(f"vocabulary {where} must list distinct names, one a line")
    return names


@dataclass(frozen=True)
class Vocabulary:
    """Object and predicate class names; index 0 of each is background, so class ``c`` is ``names[c - 1]``."""

    objects: tuple[str, ...]
    predicates: tuple[str, ...]

    @classmethod
    def vg150(cls) -> Vocabulary:
        """The 150 objects and 50 predicates of the VG150 split (see the module docstring)."""
        pkg = resources.files("tsm_kg.sgg") / "data"
        return cls(tuple(_read_lines((pkg / "vg150_objects.txt").read_text("utf-8"), "vg150_objects.txt")),
                   tuple(_read_lines((pkg / "vg150_predicates.txt").read_text("utf-8"), "vg150_predicates.txt")))

    @classmethod
    def for_folder(cls, folder: str | os.PathLike[str]) -> Vocabulary:
        """``objects.txt`` + ``predicates.txt`` of ``folder`` when both exist, else :meth:`vg150`."""
        folder = Path(folder)
        o, p = folder / "objects.txt", folder / "predicates.txt"
        if o.is_file() and p.is_file():
            return cls(tuple(_read_lines(o.read_text("utf-8"), str(o))), tuple(_read_lines(p.read_text("utf-8"), str(p))))
        return cls.vg150()

    def as_dict(self) -> dict[str, list[str]]:
        return {"objects": list(self.objects), "predicates": list(self.predicates)}

    def _lookup(self, name: str, names: Sequence[str], aliases: dict[str, str]) -> int | None:
        index = {n: k + 1 for k, n in enumerate(names)}
        n = normalize_name(name)
        for cand in (n, aliases.get(n, ""), n[:-1] if n.endswith("s") else "", n.split(" ")[-1] if n else ""):
            if cand in index:
                return index[cand]
            if cand in aliases and aliases[cand] in index:
                return index[aliases[cand]]
        return None

    def object_index(self, name: str) -> int | None:
        """Class (1-based) of an object name, or None when it maps to no class."""
        return self._lookup(name, self.objects, _OBJECT_ALIASES)

    def predicate_index(self, name: str) -> int | None:
        """Class (1-based) of a predicate, or None (no last-word fallback: "in front of" is not "of")."""
        index = {n: k + 1 for k, n in enumerate(self.predicates)}
        n = normalize_name(name)
        return index.get(n, index.get(_PREDICATE_ALIASES.get(n, ""), None))


@dataclass(frozen=True, eq=False)
class ImageAnnotation:
    """One image's ground truth in class indices.

    Attributes
    ----------
    image_id : int
    path : Path
        The image file.
    width, height : int
    boxes : ndarray (N, 4) float32
        ``(x0, y0, x1, y1)`` pixels.
    labels : ndarray (N,) int64
        Object classes, 1-based.
    relations : ndarray (M, 3) int64
        ``(subject, predicate, object)``: indices into ``boxes`` and a 1-based predicate.
    """

    image_id: int
    path: Path
    width: int
    height: int
    boxes: np.ndarray
    labels: np.ndarray
    relations: np.ndarray


def _load_json(path: Path) -> Any:
    try:
        with open(path, encoding="utf-8") as handle:
            return json.load(handle)
    except FileNotFoundError:
        raise VGFormatError(f"Visual Genome file {path} does not exist") from None
    except (OSError, ValueError) as exc:
        raise VGFormatError(f"Visual Genome file {path} cannot be read as JSON: {exc}") from None


def _image_id(entry: Any, where: str) -> int:
    if not isinstance(entry, dict):
        raise VGFormatError(f"{where}: expected an object per image, got {type(entry).__name__}")
    value = entry.get("image_id", entry.get("id"))
    if not isinstance(value, int):
        raise VGFormatError(f"{where}: entry without an integer 'image_id' (or 'id'): {str(entry)[:80]}")
    return value


def object_name(obj: Any) -> str | None:
    """The name of a Visual Genome object or relationship end: the first of ``names``, else ``name``, else None.

    Every reader of Visual Genome in the package (the SGG data here, the
    relation prior of :mod:`tsm_kg.perception.prior`) names objects this way.

    >>> object_name({"names": ["shirt", "top"], "name": "tee"}), object_name({"name": "tee"}), object_name({})
    ('shirt', 'tee', None)
    """
    if not isinstance(obj, dict):
        return None
    names = obj.get("names")
    if isinstance(names, list) and names:
        return str(names[0])
    name = obj.get("name")
    return None if name is None else str(name)


def _object_name(obj: dict[str, Any]) -> str:
    return object_name(obj) or ""


def _has_box(obj: Any) -> bool:
    try:
        return isinstance(obj, dict) and all(np.isfinite(float(obj[k])) for k in ("x", "y", "w", "h"))
    except (KeyError, TypeError, ValueError):
        return False


@dataclass(frozen=True)
class VGRelationship:
    """One relationship of ``relationships.json`` with both ends resolved to a name and a box.

    ``subject`` and ``object`` are the end records (dicts) that carry the
    name and the box: the end itself when it gives both, else the object of
    the same id elsewhere in ``relationships.json`` or in ``objects.json``.
    """

    image_id: int
    index: int
    predicate: str
    subject: dict[str, Any]
    object: dict[str, Any]


def read_relationships(folder: str | os.PathLike[str]) -> list[VGRelationship]:
    """Every relationship of a Visual Genome folder's ``relationships.json``, ends resolved.

    An end that gives only its ``object_id`` (or ``id``) is resolved from an
    end of the same id given in full anywhere in ``relationships.json``, else
    from ``objects.json`` (read only when needed, and only if present).

    Raises
    ------
    VGFormatError
        ``relationships.json`` is missing or not a list of images; a
        relationship lacks ``predicate``, ``subject`` or ``object``; an end
        has no name or box and nothing resolves it.
    """
    folder = Path(folder)
    rel_path = folder / "relationships.json"
    images = _load_json(rel_path)
    if not isinstance(images, list):
        raise VGFormatError(f"Visual Genome file {rel_path} must hold a JSON list, got {type(images).__name__}")

    def full(end: Any) -> bool:
        return object_name(end) is not None and _has_box(end)

    def key(end: Any) -> Any:
        return end.get("object_id", end.get("id")) if isinstance(end, dict) else None

    inline: dict[Any, dict[str, Any]] = {}
    for image in images:
        for rel in image.get("relationships", ()) if isinstance(image, dict) else ():
            for end in (rel.get("subject"), rel.get("object")) if isinstance(rel, dict) else ():
                if full(end) and key(end) is not None:
                    inline.setdefault(key(end), end)
    by_id: dict[Any, dict[str, Any]] | None = None
    out: list[VGRelationship] = []
    for n_img, image in enumerate(images):
        if not isinstance(image, dict) or not isinstance(image.get("relationships"), list):
            raise VGFormatError(f"{rel_path}: image entry {n_img} has no 'relationships' list")
        iid = _image_id(image, str(rel_path))
        for n_rel, rel in enumerate(image["relationships"]):
            where = f"{rel_path}: image {iid} relationship {n_rel}"
            if not isinstance(rel, dict) or "predicate" not in rel or not isinstance(rel.get("subject"), dict) \
                    or not isinstance(rel.get("object"), dict):  # fmt: skip
                raise VGFormatError(f"{where} needs 'predicate', 'subject' and 'object'")
            ends = []
            for end in (rel["subject"], rel["object"]):
                if not full(end):
                    if key(end) in inline:
                        end = inline[key(end)]
                    else:
                        if by_id is None:
                            by_id = _objects_by_id(folder / "objects.json")
                        end = by_id.get(key(end), end)
                if not full(end):
                    raise VGFormatError(f"{where}: an end has no name or box, and objects.json does not resolve it")
                ends.append(end)
            out.append(VGRelationship(iid, n_rel, str(rel["predicate"]), ends[0], ends[1]))
    return out


def _objects_by_id(path: Path) -> dict[Any, dict[str, Any]]:
    """``objects.json``'s objects by id ({} when the file is absent)."""
    if not path.is_file():
        return {}
    doc = _load_json(path)
    out: dict[Any, dict[str, Any]] = {}
    for image in doc if isinstance(doc, list) else ():
        for obj in image.get("objects", ()) if isinstance(image, dict) else ():
            if isinstance(obj, dict) and obj.get("object_id", obj.get("id")) is not None:
                out.setdefault(obj.get("object_id", obj.get("id")), obj)
    return out


def _box(obj: dict[str, Any], where: str) -> tuple[float, float, float, float]:
    try:
        x, y, w, h = (float(obj[k]) for k in ("x", "y", "w", "h"))
    except (KeyError, TypeError, ValueError):
        raise VGFormatError(f"{where}: object without numeric x, y, w, h: {str(obj)[:80]}") from None
    return x, y, x + max(w, 1.0), y + max(h, 1.0)


def _find_image(folder: Path, image_id: int, url: str | None) -> Path:
    names = [Path(url).name] if url else []
    names.append(f"{image_id}.jpg")
    for sub in ("images", "VG_100K", "VG_100K_2", "."):
        for name in names:
            cand = folder / sub / name
            if cand.is_file():
                return cand
    return folder / "images" / names[0]


def load_visual_genome(folder: str | os.PathLike[str], vocab: Vocabulary | None = None,
                       image_ids: Iterable[int] | None = None, check_images: bool = True) -> list[ImageAnnotation]:  # fmt: skip
    """Read a Visual Genome folder into :class:`ImageAnnotation` s, in ``image_data.json`` order.

    Parameters
    ----------
    folder : path
        Holds ``image_data.json``, ``objects.json``, ``relationships.json`` and the images.
    vocab : Vocabulary, optional
        Default :meth:`Vocabulary.for_folder`.
    image_ids : iterable of int, optional
        Keep only these images.
    check_images : bool
        Raise when an image file is missing.

    Images with no object left after the vocabulary mapping are skipped;
    duplicate relations (same subject, predicate, object) are kept once.

    Raises
    ------
    VGFormatError
        Naming the file and entry that breaks the format, or a missing image.
    """
    folder = Path(folder)
    vocab = vocab or Vocabulary.for_folder(folder)
    wanted = None if image_ids is None else set(image_ids)
    meta = _load_json(folder / "image_data.json")
    objects = _load_json(folder / "objects.json")
    for name, doc in (("image_data.json", meta), ("objects.json", objects)):
        if not isinstance(doc, list):
            raise VGFormatError(f"Visual Genome file {folder / name} must hold a JSON list, got {type(doc).__name__}")
    objs_by_image = {_image_id(e, str(folder / "objects.json")): e.get("objects", []) for e in objects}
    rels_by_image: dict[int, list[VGRelationship]] = {}
    for rel in read_relationships(folder):
        rels_by_image.setdefault(rel.image_id, []).append(rel)
    out = []
    for entry in meta:
        iid = _image_id(entry, str(folder / "image_data.json"))
        if wanted is not None and iid not in wanted:
            continue
        where = f"{folder / 'objects.json'} image {iid}"
        boxes: list[tuple[float, ...]] = []
        labels: list[int] = []
        by_key: dict[Any, int] = {}

        def add(obj: dict[str, Any], where: str) -> int | None:
            oid = obj.get("object_id", obj.get("id"))
            key = ("id", oid) if oid is not None else ("box", _box(obj, where), _object_name(obj))
            if key in by_key:
                return by_key[key]
            c = vocab.object_index(_object_name(obj))
            if c is None:
                by_key[key] = None  # type: ignore[assignment]
                return None
            by_key[key] = len(boxes)
            boxes.append(_box(obj, where))
            labels.append(c)
            return by_key[key]

        for obj in objs_by_image.get(iid, []):
            add(obj, where)
        triples: dict[tuple[int, int, int], None] = {}
        rwhere = f"{folder / 'relationships.json'} image {iid}"
        for rel in rels_by_image.get(iid, []):
            p = vocab.predicate_index(rel.predicate)
            s, o = add(rel.subject, rwhere), add(rel.object, rwhere)
            if p is not None and s is not None and o is not None and s != o:
                triples[(s, p, o)] = None
        if not boxes:
            continue
        path = _find_image(folder, iid, entry.get("url"))
        if check_images and not path.is_file():
            raise VGFormatError(f"image {iid} of {folder / 'image_data.json'} has no file (looked for {path})")
        out.append(ImageAnnotation(
            iid, path, int(entry.get("width", 0)), int(entry.get("height", 0)),
            np.asarray(boxes, np.float32).reshape(-1, 4), np.asarray(labels, np.int64),
            np.asarray(list(triples), np.int64).reshape(-1, 3),
        ))  # fmt: skip
    return out


# --------------------------------------------------------------------------- synthetic data

#: Classes of :func:`make_synthetic_vg`: each a shape in its own colour.
SYNTHETIC_OBJECTS = ("box", "ball", "cone", "plate")
#: Predicates of :func:`make_synthetic_vg`, fixed by the geometry of the pair.
SYNTHETIC_PREDICATES = ("on", "under", "near")
_COLOURS = {"box": (220, 40, 40), "ball": (40, 200, 60), "cone": (50, 80, 230), "plate": (230, 210, 40)}


def _draw(img: np.ndarray, kind: str, box: tuple[int, int, int, int]) -> None:
    x0, y0, x1, y1 = box
    yy, xx = np.mgrid[y0:y1, x0:x1]
    cx, cy, rx, ry = (x0 + x1 - 1) / 2, (y0 + y1 - 1) / 2, (x1 - x0) / 2, (y1 - y0) / 2
    if kind == "ball":
        m = ((xx - cx) / rx) ** 2 + ((yy - cy) / ry) ** 2 <= 1.0
    elif kind == "cone":
        m = np.abs(xx - cx) <= rx * (yy - y0 + 1) / (y1 - y0)
    else:  # box, plate: filled rectangles (plates are flat)
        m = np.ones_like(xx, dtype=bool)
    img[yy[m], xx[m]] = _COLOURS[kind]


def make_synthetic_vg(folder: str | os.PathLike[str], n_images: int = 200, size: int = 64, seed: int = 0) -> Path:
    """Write a tiny Visual Genome folder of generated images with known objects and relations.

    Each image (``size`` x ``size``, grey with noise) holds two pairs of
    shapes of random classes. In a pair the second shape stands directly on
    top of the first ("on" / "under") or beside it ("near"); the annotated
    relation has a random end as subject, so its predicate follows from the
    geometry: "on" when the subject is the upper shape, "under" when it is the
    lower one, "near" side by side. Class pairs say nothing about the
    predicate, which is what a frequency baseline cannot exploit. Files follow
    the public format including its quirks (``names`` lists and a ``name``,
    ``synsets``, upper-case predicates), plus ``objects.txt`` /
    ``predicates.txt``.

    Returns the folder.
    """
    from PIL import Image

    from tsm_kg.io.atomic import atomic_write

    folder = Path(folder)
    (folder / "images").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    meta, objects, relationships = [], [], []
    next_id = 1
    for n in range(n_images):
        iid = n + 1
        img = np.clip(rng.normal(120, 12, (size, size, 3)), 0, 255).astype(np.uint8)
        objs, rels = [], []
        half = size // 2
        for slot in range(2):  # left and right halves, one pair each
            xoff = slot * half
            a_kind, b_kind = rng.choice(SYNTHETIC_OBJECTS, 2)
            w1, h1 = int(rng.integers(8, 13)), int(rng.integers(7, 11))
            w2, h2 = int(rng.integers(7, 12)), int(rng.integers(7, 11))
            layout = rng.choice(["stack", "side"])
            if layout == "stack":
                x1 = xoff + int(rng.integers(2, half - w1 - 1))
                y1 = int(rng.integers(h2 + 4, size - h1 - 2))
                lower = (x1, y1, x1 + w1, y1 + h1)
                x2 = min(max(xoff + 1, x1 + (w1 - w2) // 2 + int(rng.integers(-2, 3))), xoff + half - w2 - 1)
                upper = (x2, y1 - h2, x2 + w2, y1)
                boxes = {"first": lower, "second": upper}
            else:
                w1, w2 = min(w1, 9), min(w2, 9)
                x1 = xoff + int(rng.integers(1, half - w1 - w2 - 3))
                y1 = int(rng.integers(4, size - max(h1, h2) - 4))
                left = (x1, y1, x1 + w1, y1 + h1)
                x2 = x1 + w1 + int(rng.integers(1, 3))
                y2 = y1 + h1 - h2  # both stand on the same line
                boxes = {"first": left, "second": (x2, y2, x2 + w2, y2 + h2)}
            ids = {}
            for role, kind in (("first", a_kind), ("second", b_kind)):
                _draw(img, str(kind), boxes[role])
                bx = boxes[role]
                ids[role] = next_id
                entry = {"object_id": next_id, "x": bx[0], "y": bx[1], "w": bx[2] - bx[0], "h": bx[3] - bx[1],
                         "synsets": [f"{kind}.n.01"]}  # fmt: skip
                if next_id % 2:
                    entry["names"] = [str(kind)]
                else:
                    entry["name"] = str(kind)
                objs.append(entry)
                next_id += 1
            subj_role = str(rng.choice(["first", "second"]))
            obj_role = "second" if subj_role == "first" else "first"
            if layout == "side":
                predicate = "near"
            else:  # second is the upper shape
                predicate = "on" if subj_role == "second" else "under"

            def ref(role: str) -> dict[str, Any]:
                e = next(o for o in objs if o["object_id"] == ids[role])
                name = e.get("name") or e["names"][0]
                return {"object_id": ids[role], "x": e["x"], "y": e["y"], "w": e["w"], "h": e["h"], "name": name}

            rels.append({"relationship_id": len(relationships) * 2 + slot + 1,
                         "predicate": predicate.upper() if slot else predicate,
                         "synsets": [], "subject": ref(subj_role), "object": ref(obj_role)})  # fmt: skip
        Image.fromarray(img).save(folder / "images" / f"{iid}.png")
        meta.append({"image_id": iid, "url": f"https://example.invalid/VG_100K/{iid}.png", "width": size,
                     "height": size, "coco_id": None, "flickr_id": None})  # fmt: skip
        objects.append({"image_id": iid, "objects": objs})
        relationships.append({"image_id": iid, "relationships": rels})
    for name, doc in (("image_data.json", meta), ("objects.json", objects), ("relationships.json", relationships)):
        atomic_write(folder / name, json.dumps(doc))
    atomic_write(folder / "objects.txt", "\n".join(SYNTHETIC_OBJECTS) + "\n")
    atomic_write(folder / "predicates.txt", "\n".join(SYNTHETIC_PREDICATES) + "\n")
    return folder


def load_image(path: str | os.PathLike[str]) -> np.ndarray:
    """An image file as RGB uint8 (H, W, 3); raises :class:`VGFormatError` naming the file."""
    from PIL import Image

    try:
        with Image.open(path) as im:
            return np.asarray(im.convert("RGB"))
    except OSError as exc:
        raise VGFormatError(f"image {path} cannot be read: {exc}") from None
