"""Build configurations (FORMATS.md section 5): what ``tsm-kg build`` turns into a TSM.

The file is YAML; every path in it is relative to the folder of the config
file itself, so a config can sit beside its inputs and be moved with them::

    topology: topology.yaml          # the topology annotation (FORMATS.md 2)
    rooms:                           # EITHER one ScanNet sequence per room ...
      room_1: scans/scene0000_00
    exploration:                     # ... OR one exploration video and its log
      video: explore/                # ScanNet layout, poses in the map frame
      log: trajectory.csv            # t,x,y[,yaw] (FORMATS.md 3)
      robot_speed: 0.2               # v, m/s
      log_interval: 2.0              # n, s
      fps: 30                        # optional: frame i at i / fps without timestamps.txt
    detector: scannet-labels         # a backend name, or a mapping:
    # detector: {name: torch-rcnn, weights: model.pt, classes: classes.txt}
    perception:                      # optional: PerceptionParams overrides
      same_node_threshold: 0.5
    name: demo_house                 # optional: the TSM's name (default: tsm)
    robot_radius: 0.0                # optional: metres, for edge distances

Exactly one of ``rooms:`` and ``exploration:`` must be given. In a detector
mapping, ``name`` picks the backend and every other key is passed to it as
an option; the values of ``weights``, ``classes``, ``model`` (files) and
``path`` (a folder) are paths, resolved like every other path. The ``perception:`` keys are checked against
:class:`~tsm_kg.perception.pipeline.PerceptionParams` when the build starts
(:func:`tsm_kg.build.build`), not here, so that reading a config imports
nothing of perception. Reading is strict: an unknown key, a missing key, a
wrong type, a path that does not exist or a room id that is not an id is a
:class:`~tsm_kg.errors.ConfigError` whose message starts with the file and
names the key.

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> (d / "topology.yaml").write_text("map: map.yaml\\n")
14
>>> (d / "scans" / "kitchen").mkdir(parents=True)
>>> _ = (d / "build.yaml").write_text("topology: topology.yaml\\nrooms:\\n  room_1: scans/kitchen\\n"
...                                   "detector: scannet-labels\\n")
>>> cfg = read(d / "build.yaml")
>>> cfg.mode, cfg.rooms["room_1"] == d / "scans" / "kitchen", cfg.detector.name
('rooms', True, 'scannet-labels')
>>> _ = (d / "bad.yaml").write_text("topology: topology.yaml\\ndetector: scannet-labels\\n")
>>> read(d / "bad.yaml")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
tsm_kg.errors.ConfigError: .../bad.yaml: give exactly one of 'rooms' (per-room sequences) and 'exploration' (one video), not neither
"""

from __future__ import annotations

import math
import os
import stat
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tsm_kg.errors import ConfigError, FormatError
from tsm_kg.io.files import read_yaml, shown
from tsm_kg.model import check_id

__all__ = ["BuildConfig", "DetectorConfig", "ExplorationConfig", "read", "from_dict", "MODE_ROOMS", "MODE_EXPLORATION"]

MODE_ROOMS = "rooms"
MODE_EXPLORATION = "exploration"

_TOP_KEYS = ("topology", "rooms", "exploration", "detector", "perception", "name", "robot_radius")
_EXPLORATION_KEYS = ("video", "log", "robot_speed", "log_interval", "fps")
#: Detector options whose values are paths (resolved against the config's folder): key -> "file" or "dir".
PATH_OPTIONS = {"weights": "file", "classes": "file", "model": "file", "path": "dir"}


@dataclass(frozen=True)
class DetectorConfig:
    """A detector backend by name, with its options (paths already resolved)."""

    name: str
    options: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ExplorationConfig:
    """One exploration video split by its log (FORMATS.md 3 and 5).

    ``robot_speed`` (v, m/s) and ``log_interval`` (n, s) enter D_threshold
    (paper eq. 29, :func:`tsm_kg.perception.split.d_threshold`); ``fps`` gives
    frame timestamps when the video has no ``timestamps.txt``.
    """

    video: Path
    log: Path
    robot_speed: float
    log_interval: float
    fps: float = 30.0


@dataclass(frozen=True)
class BuildConfig:
    """A build configuration read from ``source``; every path is absolute or relative to the cwd.

    Exactly one of ``rooms`` (room id -> sequence folder) and ``exploration``
    is set; :attr:`mode` says which.
    """

    source: Path
    topology: Path
    detector: DetectorConfig
    rooms: Mapping[str, Path] | None = None
    exploration: ExplorationConfig | None = None
    perception: Mapping[str, Any] = field(default_factory=dict)
    name: str = "tsm"
    robot_radius: float = 0.0

    @property
    def mode(self) -> str:
        """``"rooms"`` or ``"exploration"``."""
        return MODE_ROOMS if self.rooms is not None else MODE_EXPLORATION


def read(path: str | os.PathLike[str]) -> BuildConfig:
    """Read and check a build configuration file.

    Raises
    ------
    ConfigError
        The file is missing, is not YAML, or breaks a rule of the format
        (the message names the file and the key).
    """
    p = Path(path)
    data = read_yaml(p, "build configuration", error=ConfigError, missing="build configuration not found")
    return from_dict(data, p)


def from_dict(data: Any, source: str | os.PathLike[str]) -> BuildConfig:
    """Check a parsed configuration; paths resolve against ``source``'s folder."""
    src = Path(source)
    base = src.parent
    if not isinstance(data, dict):
        raise ConfigError(f"{src}: expected a mapping of keys at the top level, got {_kind(data)}")
    unknown = sorted(_cut(str(k)) for k in data if k not in _TOP_KEYS)
    if unknown:
        raise ConfigError(f"{src}: unknown key(s) {', '.join(unknown)}; known: {', '.join(_TOP_KEYS)}")
    if "topology" not in data:
        raise ConfigError(f"{src}: missing key 'topology' (the topology annotation, FORMATS.md 2)")
    topology = _path(src, base, "topology", data["topology"], want="file")
    has_rooms, has_explore = data.get("rooms") is not None, data.get("exploration") is not None
    if has_rooms == has_explore:
        which = "both" if has_rooms else "neither"
        raise ConfigError(f"{src}: give exactly one of 'rooms' (per-room sequences) and 'exploration' "
                          f"(one video), not {which}")
    rooms = _rooms(src, base, data["rooms"]) if has_rooms else None
    exploration = _exploration(src, base, data["exploration"]) if has_explore else None
    if "detector" not in data:
        raise ConfigError(f"{src}: missing key 'detector' (e.g. detector: scannet-labels)")
    detector = _detector(src, base, data["detector"])
    perception = data.get("perception") or {}
    if not isinstance(perception, dict):
        raise ConfigError(f"{src}: 'perception' must be a mapping of parameters, got {_kind(perception)}")
    name = data.get("name", "tsm")
    if not isinstance(name, str) or len(name) > 200:
        raise ConfigError(f"{src}: key 'name': expected an id ([A-Za-z][A-Za-z0-9_]*), got {_kind(name)}")
    try:
        check_id(name, "name")
    except FormatError as exc:
        raise ConfigError(f"{src}: key 'name': {exc}") from None
    radius = _number(src, "robot_radius", data.get("robot_radius", 0.0), minimum=0.0, strict=False)
    return BuildConfig(src, topology, detector, rooms, exploration, dict(perception), name, radius)


def _rooms(src: Path, base: Path, raw: Any) -> dict[str, Path]:
    if not isinstance(raw, dict) or not raw:
        raise ConfigError(f"{src}: 'rooms' must map room ids to sequence folders (room_1: scans/room_1), "
                          f"got {_kind(raw)}")
    out: dict[str, Path] = {}
    for room_id, folder in raw.items():
        if not isinstance(room_id, str) or len(room_id) > 200:
            raise ConfigError(f"{src}: key 'rooms': room id {shown(room_id)} is not a valid id")
        try:
            check_id(room_id, "room id")
        except FormatError as exc:
            raise ConfigError(f"{src}: key 'rooms': {exc}") from None
        out[room_id] = _path(src, base, f"rooms.{room_id}", folder, want="dir")
    return out


def _exploration(src: Path, base: Path, raw: Any) -> ExplorationConfig:
    if not isinstance(raw, dict):
        raise ConfigError(f"{src}: 'exploration' must be a mapping with keys {', '.join(_EXPLORATION_KEYS)}, "
                          f"got {_kind(raw)}")
    unknown = sorted(_cut(str(k)) for k in raw if k not in _EXPLORATION_KEYS)
    if unknown:
        raise ConfigError(f"{src}: unknown key(s) exploration.{', exploration.'.join(unknown)}; "
                          f"known: {', '.join(_EXPLORATION_KEYS)}")
    for key in ("video", "log", "robot_speed", "log_interval"):
        if key not in raw:
            raise ConfigError(f"{src}: missing key 'exploration.{key}'")
    return ExplorationConfig(
        video=_path(src, base, "exploration.video", raw["video"], want="dir"),
        log=_path(src, base, "exploration.log", raw["log"], want="file"),
        robot_speed=_number(src, "exploration.robot_speed", raw["robot_speed"], minimum=0.0),
        log_interval=_number(src, "exploration.log_interval", raw["log_interval"], minimum=0.0),
        fps=_number(src, "exploration.fps", raw.get("fps", 30.0), minimum=0.0),
    )


def _detector(src: Path, base: Path, raw: Any) -> DetectorConfig:
    if isinstance(raw, str) and raw:
        return DetectorConfig(raw, {})
    if not isinstance(raw, dict):
        raise ConfigError(f"{src}: 'detector' must be a backend name or a mapping with 'name', got {_kind(raw)}")
    if not isinstance(raw.get("name"), str) or not raw["name"]:
        raise ConfigError(f"{src}: missing key 'detector.name' (the backend, e.g. torch-rcnn)")
    options: dict[str, Any] = {}
    for key, value in raw.items():
        if key == "name":
            continue
        if key in PATH_OPTIONS:
            value = str(_path(src, base, f"detector.{key}", value, want=PATH_OPTIONS[key]))
        options[str(key)] = value
    return DetectorConfig(raw["name"], options)


def _path(src: Path, base: Path, key: str, value: Any, *, want: str) -> Path:
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"{src}: key '{key}' must be a path relative to the config file, got {_kind(value)}")
    if "\x00" in value:
        raise ConfigError(f"{src}: key '{key}': {shown(value)} is not a path (it holds a NUL byte)")
    p = base / value
    try:
        mode = p.stat().st_mode
    except OSError:
        mode = None
    if want == "dir" and (mode is None or not stat.S_ISDIR(mode)):
        what = "not found" if mode is None else "is not a folder"
        raise ConfigError(f"{src}: key '{key}': folder {shown(value)} {what} (looked for {p})")
    if want == "file" and (mode is None or not stat.S_ISREG(mode)):
        what = "not found" if mode is None else ("is a folder" if stat.S_ISDIR(mode) else "is not a regular file")
        raise ConfigError(f"{src}: key '{key}': file {shown(value)} {what} (looked for {p})")
    return p


#: Upper bounds of the numbers of a configuration (docs/limits.md): beyond them no robot or
#: recording makes sense, and products such as v * n (eq. 29) could overflow.
MAXIMA = {"robot_radius": 1e3, "exploration.robot_speed": 1e3, "exploration.log_interval": 1e6,
          "exploration.fps": 1e6}


def _number(src: Path, key: str, value: Any, *, minimum: float, strict: bool = True) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or (value <= minimum if strict else value < minimum):
        rel = ">" if strict else ">="
        raise ConfigError(f"{src}: key '{key}' must be a number {rel} {minimum:g}, "
                          f"got {_kind(value) if isinstance(value, (dict, list)) or value is None else repr(value)}")
    if value > MAXIMA.get(key, math.inf):
        raise ConfigError(f"{src}: key '{key}' must be at most {MAXIMA[key]:g}, got {value!r}")
    return float(value)


def _cut(text: str) -> str:
    return text if len(text) <= 40 else text[:37] + "..."


def _kind(value: Any) -> str:
    if value is None:
        return "nothing"
    if isinstance(value, dict):
        return "an empty mapping {}" if not value else f"a mapping of {len(value)} key(s)"
    if isinstance(value, list):
        return "an empty list []" if not value else f"a list of {len(value)} item(s)"
    text = repr(value)
    return f"{type(value).__name__} {text if len(text) <= 60 else text[:57] + '...'}"
