"""Scenes: a room as data (floor, boxes such as walls and a table, spheres, target markers, a
camera, a light), the clip it shows and the edit script played on it; read from and written to
TOML or JSON. Boxes are also the obstacles edits go around.

Units are the clip's; the up axis is +Y (as in BVH). A box is given by its two opposite corners.
Every object has a name, unique in the scene, so edit scripts can refer to it.
"""

import json
from dataclasses import MISSING, asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from mocap.files import atomic_write, read_table

LIMIT = 1e9  # the largest coordinate or size a scene takes, in the clip's units (a million kilometres of millimetres)
RANGES = {"color": (0.0, 1.0), "fov_deg": (1.0, 179.0)}  # the numbers with narrower ranges than +-LIMIT


@dataclass(frozen=True)
class Solid:
    """What a box and a sphere share: a name (unique in its scene: scripts refer to it), a
    ``center`` (3,) and a ``top`` (the height of its highest point), and the two points scripts
    name on it."""

    name: str

    def point(self, where="top"):
        """(3,) a named point: ``top`` (the middle of its top) or ``center``."""
        if where not in ("top", "center"):
            raise ValueError(f"{type(self).__name__.lower()} {self.name!r}: expected a point 'top' or 'center', found {where!r}")
        middle = np.array(self.center, np.float64)
        if where == "top":
            middle[1] = self.top
        return middle


@dataclass(frozen=True)
class Box(Solid):
    """An axis-aligned box ``[lo, hi]`` (each (3,))."""

    lo: tuple
    hi: tuple
    color: tuple = (0.42, 0.5, 0.62)

    def __post_init__(self):
        lo, hi = np.asarray(self.lo, np.float64), np.asarray(self.hi, np.float64)
        if lo.shape != (3,) or hi.shape != (3,) or not (np.isfinite(lo).all() and np.isfinite(hi).all()):
            raise ValueError(f"box {self.name!r}: corners must be three finite numbers each")
        if not (lo < hi).all():
            raise ValueError(f"box {self.name!r}: expected min < max on every axis, found min {lo.tolist()} max {hi.tolist()}")

    @property
    def top(self):
        return float(self.hi[1])

    @property
    def center(self):
        return 0.5 * (np.asarray(self.lo, np.float64) + np.asarray(self.hi, np.float64))

    def entry(self, a, b):
        """(...,) where along segments ``a`` to ``b`` (..., 3) they enter the box, in [0, 1]; NaN
        where they miss it (slab test)."""
        a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
        d = b - a
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (np.asarray(self.lo) - a) / d, (np.asarray(self.hi) - a) / d
        flat = d == 0  # parallel to a slab: inside it or never
        inside = (a >= np.asarray(self.lo)) & (a <= np.asarray(self.hi))
        t1 = np.where(flat, np.where(inside, -np.inf, np.inf), t1)
        t2 = np.where(flat, np.where(inside, np.inf, -np.inf), t2)
        near, far = np.minimum(t1, t2).max(-1), np.maximum(t1, t2).min(-1)
        hit = (near <= far) & (far >= 0.0) & (near <= 1.0)
        return np.where(hit, np.clip(near, 0.0, 1.0), np.nan)


@dataclass(frozen=True)
class Sphere(Solid):
    """A ball: ``center`` (3,), ``radius`` > 0."""

    center: tuple
    radius: float
    color: tuple = (0.6, 0.6, 0.65)

    @property
    def top(self):
        return float(self.center[1]) + self.radius


@dataclass(frozen=True)
class Marker:
    """A target point drawn as a small red cube (the original work's red and blue points)."""

    name: str
    at: tuple
    color: tuple = (0.85, 0.1, 0.1)

    def point(self, where="top"):
        """(3,) where it is (any point of a marker is the marker)."""
        return np.asarray(self.at, np.float64)


KINDS = {"box": Box, "sphere": Sphere, "marker": Marker}
RENAMED = {"min": "lo", "max": "hi"}  # as files and scripts spell a box's corners
SHOWN = {v: k for k, v in RENAMED.items()}
LIGHT = (0.4, 0.8, 0.45)  # the direction light comes from, by default (above, front, side)
POINT_KEYS = {"lo": 3, "hi": 3, "center": 3, "at": 3, "color": 3, "eye": 3, "target": 3, "direction": 3, "slope": 2}


@dataclass(frozen=True)
class Scene:
    """A room: floor height and slope (rise per unit of x and of z), objects, camera (eye, target,
    fov_deg; None: framed on the clip), light direction, and the paths (relative to the scene
    file) of the clip it shows and of an edit script."""

    floor: float = 0.0
    slope: tuple = (0.0, 0.0)
    objects: tuple = ()
    camera: dict | None = None
    light: tuple = LIGHT
    clip: str | None = None
    edits: str | None = None
    units: str = "the clip's"
    source: str | None = field(default=None, compare=False)

    def __post_init__(self):
        names = [o.name for o in self.objects]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"object names must be unique in a scene, found {twice} more than once")

    def get(self, name):
        found = next((o for o in self.objects if o.name == name), None)
        if found is None:
            raise ValueError(f"no object named {name!r}; the scene has {', '.join(o.name for o in self.objects) or 'none'}")
        return found

    @property
    def boxes(self):
        return [o for o in self.objects if isinstance(o, Box)]

    @property
    def markers(self):
        return [o for o in self.objects if isinstance(o, Marker)]

    def path(self, relative):
        """A path the scene names, relative to the scene file."""
        return None if relative is None else Path(self.source).parent / relative if self.source else Path(relative)

    def with_object(self, obj):
        """The scene with ``obj`` added, or replacing the object of its name."""
        others = tuple(o for o in self.objects if o.name != obj.name)
        return replace(self, objects=others + (obj,))

    def without(self, name):
        self.get(name)
        return replace(self, objects=tuple(o for o in self.objects if o.name != name))

    def to_dict(self):
        out = {"units": self.units, "floor": {"height": self.floor, "slope": list(self.slope)},
               "light": {"direction": list(self.light)}}
        if self.clip:
            out["clip"] = self.clip
        if self.edits:
            out["edits"] = self.edits
        if self.camera:
            out["camera"] = {k: list(v) if isinstance(v, tuple) else v for k, v in self.camera.items()}
        for kind, cls in KINDS.items():
            items = [{SHOWN.get(k, k): list(v) if isinstance(v, tuple) else v for k, v in asdict(o).items()}
                     for o in self.objects if isinstance(o, cls)]
            if items:
                out[kind] = items
        return out


def _number(where, key, value, positive=False):
    low, high = RANGES.get(key, (-LIMIT, LIMIT))
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not low <= value <= high or (positive and value <= 0):
        span = f"a positive number up to {high:g}" if positive else f"a number from {low:g} to {high:g}"
        raise ValueError(f"{where}: {SHOWN.get(key, key)!r}: expected {span}, found {value!r}")
    return float(value)


def _point(where, key, value):
    size = POINT_KEYS[key]
    if not (isinstance(value, (list, tuple)) and len(value) == size):
        raise ValueError(f"{where}: {SHOWN.get(key, key)!r}: expected {size} numbers, found {value!r}")
    return tuple(_number(where, key, v) for v in value)


def make(kind, where, data):
    """An object of ``kind`` (box, sphere, marker) from a dict; ``ValueError`` naming the entry."""
    cls = KINDS.get(kind)
    if cls is None:
        raise ValueError(f"{where}: unknown object kind {kind!r}; kinds are {', '.join(KINDS)}")
    data = {RENAMED.get(k, k): v for k, v in data.items()}
    fields = {f for f in cls.__dataclass_fields__}
    unknown = sorted(set(data) - fields)
    if unknown:
        raise ValueError(f"{where}: unknown keys {unknown}; a {kind} has {sorted(SHOWN.get(f, f) for f in fields)}")
    name = data.get("name")
    if not isinstance(name, str) or not name or ":" in name:
        raise ValueError(f"{where}: 'name': expected a name without ':', found {name!r}")
    values = {"name": name}
    for key, value in data.items():
        if key == "name":
            continue
        values[key] = _point(where, key, value) if key in POINT_KEYS else _number(where, key, value, positive=True)
    needed = [f for f, spec in cls.__dataclass_fields__.items() if spec.default is MISSING and f not in values]
    if needed:
        raise ValueError(f"{where}: a {kind} needs {', '.join(repr(SHOWN.get(f, f)) for f in needed)}")
    try:
        return cls(**values)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{where}: {e}") from None


def parse_scene(data, source=None):
    """A ``Scene`` from its parsed TOML/JSON."""
    where = source or "<scene>"
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a table")
    unknown = sorted(set(data) - {"units", "floor", "light", "camera", "clip", "edits", *KINDS})
    if unknown:
        raise ValueError(f"{where}: unknown keys {unknown}")
    floor, light, camera = data.get("floor", {}), data.get("light", {}), data.get("camera")
    for section, table, keys in (("floor", floor, {"height", "slope"}), ("light", light, {"direction"})):
        if not isinstance(table, dict) or set(table) - keys:
            raise ValueError(f"{where}: [{section}]: expected a table of {', '.join(sorted(keys))}, found {table!r}")
    objects = []
    for kind in KINDS:
        items = data.get(kind, [])
        if not isinstance(items, list):
            raise ValueError(f"{where}: {kind!r}: expected a list of [[{kind}]] tables")
        objects += [make(kind, f"{where}: {kind} {i + 1}", item) for i, item in enumerate(items)]
    if camera is not None:
        if not isinstance(camera, dict) or {"eye", "target"} - set(camera) or set(camera) - {"eye", "target", "fov_deg"}:
            raise ValueError(f"{where}: [camera]: expected eye, target and optionally fov_deg")
        at = f"{where}: [camera]"
        camera = {"eye": _point(at, "eye", camera["eye"]), "target": _point(at, "target", camera["target"]),
                  "fov_deg": _number(at, "fov_deg", camera.get("fov_deg", 45.0))}
        if camera["eye"] == camera["target"]:
            raise ValueError(f"{at}: 'eye' and 'target' are the same point {list(camera['eye'])}: the camera looks from its eye "
                             "towards its target")
    for key in ("clip", "edits", "units"):
        if key in data and not isinstance(data[key], str):
            raise ValueError(f"{where}: {key!r}: expected a string")
    direction = _point(f"{where}: [light]", "direction", light.get("direction", list(LIGHT)))
    if not any(direction):
        raise ValueError(f"{where}: [light] direction: expected a direction, found (0, 0, 0)")
    return Scene(_number(f"{where}: [floor]", "height", floor.get("height", 0.0)),
                 _point(f"{where}: [floor]", "slope", floor.get("slope", [0.0, 0.0])),
                 tuple(objects), camera, direction,
                 data.get("clip"), data.get("edits"), data.get("units", "the clip's"), source)


def load_scene(path):
    """Read a scene file (``.toml`` or ``.json``)."""
    return parse_scene(read_table(path), str(path))


def save_scene(scene, path):
    """Write ``scene`` to ``path`` (TOML, or JSON for ``.json``) atomically."""
    path = Path(path)
    data = scene.to_dict()
    if path.suffix.lower() == ".json":
        text = json.dumps(data, indent=1)
    else:
        import tomli_w

        text = tomli_w.dumps(data)
    atomic_write(path, lambda f: f.write(text.encode()))
