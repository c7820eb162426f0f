"""Humanoid body parts on any skeleton, through joint-name mapping files.

A mapping file (TOML, see ``mocap/mappings/``) names the joints that play each *role*:

    name = "mine"
    signature = ["Ab"]              # optional: joints that tell this convention from similar ones
    [joints]
    head = "Head"
    left_shoulder = "LeftArm"       # the joint at the shoulder (its bone is the upper arm)
    left_toe = ["LeftToeBase", "LeftToe"]   # alternatives: the first the skeleton has is used
    ...
    [limits]                        # optional, over mocap.anatomy.DEFAULTS (degrees)
    knee = [0, 140]

Roles per side: ``clavicle`` (optional), ``shoulder``, ``elbow``, ``wrist``, ``hip``, ``knee``,
``ankle``, ``toe`` (optional); and ``head``. ``pelvis`` (the root sub-base) defaults to the lowest
common ancestor of the two hips and ``chest`` (the sterno-clavicular sub-base) to that of the
two arms; a file may name them. As in the original work the body then splits into six chains
meeting at those two sub-bases: ``trunk`` (pelvis to chest), ``head`` (chest to head), the arms
(chest to wrist) and the legs (pelvis to ankle). Effectors are named by body part, the same on
every skeleton: ``left_hand``, ``right_hand`` (the wrists), ``left_foot``, ``right_foot`` (the
ankles) and ``head``; any joint may be named as an effector too. A skeleton whose every joint
name starts with one prefix ending in a separator (``rig_Hips``, ``rig_LeftArm``, ...) is matched
with the prefix where no mapping fits its names as they are.
"""

import os
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from mocap.anatomy import check_limits
from mocap.messages import shown
from mocap.files import read_table

SIDES = ("left", "right")
SEPARATORS = "_:|.-"  # what ends a prefix every joint name shares (rig_, mixamorig:, Armature|)
LIMB_ROLES = ("clavicle", "shoulder", "elbow", "wrist", "hip", "knee", "ankle", "toe")
OPTIONAL = {"pelvis", "chest"} | {f"{s}_{r}" for s in SIDES for r in ("clavicle", "toe")}
ROLES = ("pelvis", "chest", "head") + tuple(f"{s}_{r}" for s in SIDES for r in LIMB_ROLES)
EFFECTORS = {"left_hand": "left_wrist", "right_hand": "right_wrist", "left_foot": "left_ankle",
             "right_foot": "right_ankle", "head": "head"}
MAPPING_HELP = ("write a mapping file (TOML) that names your joints, e.g.\n"
                "  [joints]\n  head = \"Head\"\n  left_shoulder = \"LeftArm\"\n  left_elbow = \"LeftForeArm\"\n"
                "  left_wrist = \"LeftHand\"\n  left_hip = \"LeftUpLeg\"\n  left_knee = \"LeftLeg\"\n"
                "  left_ankle = \"LeftFoot\"\n  ... (the same for right_)\n"
                "and pass it with --map FILE (roles: " + ", ".join(ROLES) + ")")


@dataclass(frozen=True)
class Mapping:
    """A joint-name mapping: ``joints`` maps each role to the joint names that may play it."""

    name: str
    joints: dict
    signature: tuple = ()
    description: str = ""
    source: str | None = None
    limits: dict | None = None  # {joint type: degrees} over ``mocap.anatomy.DEFAULTS``

    def resolve(self, skeleton, prefix=""):
        """``({role: joint index}, {role: names tried})`` for the roles found and the missing ones,
        each name looked up with ``prefix`` before it."""
        found, missing = {}, {}
        for role, names in self.joints.items():
            hit = next((prefix + n for n in names if prefix + n in skeleton._index), None)
            if hit is None:
                missing[role] = names
            else:
                found[role] = skeleton._index[hit]
        return found, missing


def load_mapping(path):
    """Read a mapping file; ``ValueError`` naming the file and the bad entry."""
    path = Path(path)
    data = read_table(path)
    joints = data.get("joints")
    if not isinstance(joints, dict) or not joints:
        raise ValueError(f"{path}: expected a [joints] table mapping roles to joint names")
    out = {}
    for role, names in joints.items():
        if role not in ROLES:
            raise ValueError(f"{path}: unknown role {shown(role)}; roles are {', '.join(ROLES)}")
        names = [names] if isinstance(names, str) else names
        if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
            raise ValueError(f"{path}: role {shown(role)} must name a joint or a list of joints, found {shown(joints[role])}")
        out[role] = tuple(names)
    signature = data.get("signature", [])
    if not isinstance(signature, list) or not all(isinstance(n, str) for n in signature):
        raise ValueError(f"{path}: signature must be a list of joint names")
    limits = data.get("limits", {})
    if not isinstance(limits, dict):
        raise ValueError(f"{path}: expected a [limits] table of joint types")
    check_limits(limits, f"{path}: [limits]")
    return Mapping(str(data.get("name", path.stem)), out, tuple(signature), str(data.get("description", "")), str(path),
                   limits)


def shipped_mappings():
    """The mappings that come with fabrik-mocap, by name."""
    return dict(_shipped())


@lru_cache(maxsize=1)
def _shipped():
    folder = resources.files("mocap") / "mappings"
    maps = [load_mapping(Path(str(folder / f.name))) for f in folder.iterdir() if f.name.endswith(".toml")]
    return {m.name: m for m in sorted(maps, key=lambda m: m.name)}


@dataclass(frozen=True, eq=False)
class Humanoid:
    """A skeleton's body parts: ``joints`` maps each role found to its joint index. Its paths,
    limbs, point names and limits are worked out once each (an edit asks for them hundreds of
    times; a detected body is kept with its skeleton, so once per skeleton): ``path``'s arrays are
    shared, read-only, and so is what ``memo`` keeps."""

    skeleton: object
    mapping: Mapping
    joints: dict
    _known: dict = field(default_factory=dict, init=False, repr=False)  # (what, args) -> answer

    def joint(self, role):
        return self.joints[role]

    @property
    def limits(self):
        """``{joint type: degrees}``: the anatomical limits (``mocap.anatomy``), the mapping's
        ``[limits]`` over the defaults (a new dict each call)."""
        return dict(self.memo("limits", lambda: check_limits(self.mapping.limits or {})))

    def memo(self, key, make):
        """``make()``, worked out once per body under ``key`` (callers must not change what it returns)."""
        if key not in self._known:
            self._known[key] = make()
        return self._known[key]

    def point_names(self):
        """``{joint index: name}``, the one name of each body point (in reports): its role (the first
        of ``ROLES`` where it plays several), else its joint name in the file."""
        if "points" not in self._known:
            names = dict(enumerate(self.skeleton.names))
            for role in reversed(ROLES):
                if role in self.joints:
                    names[self.joints[role]] = role
            self._known["points"] = names
        return dict(self._known["points"])

    def translating_joint(self):
        """The joint whose position channels carry the pelvis: the pelvis or its nearest ancestor
        with all three; -1 if none has them."""
        sk = self.skeleton
        j = self.joints["pelvis"]
        while j >= 0 and (sk.pos_cols[j] < 0).any():
            j = int(sk.parents[j])
        return j

    def effector(self, name):
        """Joint index of a body-part effector (``left_hand`` ...) or of a raw joint name."""
        if name in EFFECTORS:
            return self.joints[EFFECTORS[name]]
        try:
            return self.skeleton.index(name)
        except KeyError:
            raise ValueError(f"unknown effector {shown(name)}: expected one of {', '.join(EFFECTORS)} or a joint name") from None

    def path(self, top, bottom):
        """Joint indices from ``top`` down to ``bottom`` (roles or indices), top first."""
        top = self.joints[top] if isinstance(top, str) else int(top)
        bottom = self.joints[bottom] if isinstance(bottom, str) else int(bottom)
        key = ("path", top, bottom)
        if key not in self._known:
            out = [bottom]
            while out[-1] != top:
                out.append(int(self.skeleton.parents[out[-1]]))
            self._known[key] = np.array(out[::-1])
            self._known[key].flags.writeable = False
        return self._known[key]

    def chains(self):
        """The six chains of the original work, ``{name: joint indices from their sub-base}``."""
        out = {"trunk": self.path("pelvis", "chest"), "head": self.path("chest", "head")}
        for s in SIDES:
            out[f"{s}_arm"] = self.path("chest", f"{s}_wrist")
            out[f"{s}_leg"] = self.path("pelvis", f"{s}_ankle")
        return out

    def limb(self, effector):
        """``(base, effector)`` joints of the limb an effector ends (the arm from the shoulder, the
        leg from the hip, the head from the chest), for a raw joint: its grandparent."""
        key = ("limb", effector)
        if key not in self._known:
            if effector in ("left_hand", "right_hand"):
                base = self.joints[effector.split("_")[0] + "_shoulder"]
            elif effector in ("left_foot", "right_foot"):
                base = self.joints[effector.split("_")[0] + "_hip"]
            elif effector == "head":
                base = self.joints["chest"]
            else:
                base = joint_limb(self.skeleton, self.effector(effector))
            self._known[key] = base, self.effector(effector)
        return self._known[key]


def joint_limb(skeleton, j):
    """The base of the chain that moves joint ``j`` as an effector named by its joint name: its
    grandparent (its parent below a root); ``ValueError`` for a root."""
    base = j
    for _ in range(2):
        if skeleton.parents[base] < 0:
            break
        base = int(skeleton.parents[base])
    if base == j:
        raise ValueError(f"joint {skeleton.names[j]!r} has no parent to move it from")
    return base


def _ancestors(skeleton, j):
    out = []
    while j >= 0:
        out.append(j)
        j = int(skeleton.parents[j])
    return out


def _common_ancestor(skeleton, a, b):
    up = set(_ancestors(skeleton, a))
    return next(j for j in _ancestors(skeleton, b) if j in up)


def name_prefix(skeleton):
    """The prefix all the skeleton's joint names share, up to its last ``SEPARATORS`` character
    (``"rig_"`` for ``rig_Hips``, ``rig_LeftArm``, ...), or ``""``."""
    common = os.path.commonprefix([n for n, e in zip(skeleton.names, skeleton.end_site) if not e])
    return common[:max(common.rfind(c) for c in SEPARATORS) + 1]


def _fit(skeleton, mapping, prefix=""):
    """``(Humanoid, None)``, or ``(None, reason)`` where the mapping does not fit (its names
    looked up with ``prefix``)."""
    found, _ = mapping.resolve(skeleton, prefix)
    required = [r for r in ROLES if r not in OPTIONAL and r not in found]
    if required:
        names = ", ".join(f"{r} ({' or '.join(map(repr, mapping.joints.get(r, ('unnamed',))))})" for r in required)
        return None, f"lacks {names}" + (f" (each tried with the prefix {prefix!r})" if prefix else "")
    sk = skeleton
    found.setdefault("chest", _common_ancestor(sk, found["left_shoulder"], found["right_shoulder"]))
    found.setdefault("pelvis", _common_ancestor(sk, found["left_hip"], found["right_hip"]))
    below = [("pelvis", "chest"), ("chest", "head")]  # (upper, lower): upper must be a strict ancestor
    for s in SIDES:
        limb = ["chest", f"{s}_clavicle", f"{s}_shoulder", f"{s}_elbow", f"{s}_wrist"]
        leg = ["pelvis", f"{s}_hip", f"{s}_knee", f"{s}_ankle", f"{s}_toe"]
        for part in (limb, leg):
            part = [r for r in part if r in found]
            below += list(zip(part, part[1:]))
    for upper, lower in below:
        u, b = found[upper], found[lower]
        if u == b or u not in _ancestors(sk, b):
            return None, f"has {sk.names[b]!r} ({lower}) outside the part below {sk.names[u]!r} ({upper})"
    return Humanoid(skeleton, mapping, found), None


DETECTED_KEPT = 1024  # skeletons whose detected mapping is remembered
_DETECTED: dict[tuple, tuple[str, dict]] = {}  # (names, parents bytes) -> (shipped mapping's name, its joints)


def humanoid(skeleton, mapping=None):
    """The ``Humanoid`` of ``skeleton``.

    mapping: a ``Mapping``, a mapping file's path, the name of a shipped one, or None to detect:
    of the shipped mappings that fit (every required role found, the structure consistent),
    the one with most signature joints present, then most roles found; names are tried as they
    are, then (where nothing fits) with the skeleton's ``name_prefix``.
    ``ValueError`` saying what could not be mapped and how to write a mapping file.
    """
    if mapping is None and "_humanoid" in skeleton.__dict__:  # (a skeleton is read-only: its body is kept with it)
        return skeleton.__dict__["_humanoid"]
    key = (skeleton.names, skeleton.parents.tobytes())
    if mapping is None and key in _DETECTED:  # (detection and the fit read only the names and the tree)
        name, joints = _DETECTED[key]
        return _kept(skeleton, Humanoid(skeleton, shipped_mappings()[name], dict(joints)))
    prefixes = dict.fromkeys(["", name_prefix(skeleton)])
    if mapping is not None:
        if isinstance(mapping, (str, Path)):
            shipped = shipped_mappings()
            mapping = shipped[mapping] if str(mapping) in shipped else load_mapping(mapping)
        for prefix in prefixes:
            body, why = _fit(skeleton, mapping, prefix)
            if body is not None:
                return body
        raise ValueError(f"mapping {mapping.name!r} does not fit this skeleton: it {why}")
    reasons = {}
    for prefix in prefixes:
        fits = []
        for m in shipped_mappings().values():
            body, why = _fit(skeleton, m, prefix)
            if body is None:
                reasons.setdefault(m.name, why)
            else:
                fits.append((sum(prefix + n in skeleton._index for n in m.signature), len(m.resolve(skeleton, prefix)[0]), m.name,
                             body))
        if fits:
            body = max(fits, key=lambda f: f[:2])[3]
            if len(_DETECTED) >= DETECTED_KEPT:
                _DETECTED.clear()
            _DETECTED[key] = (body.mapping.name, dict(body.joints))
            return _kept(skeleton, body)
    joints = [n for n, e in zip(skeleton.names, skeleton.end_site) if not e]
    nearest = min(reasons, key=lambda n: reasons[n].count("("))
    listed = ", ".join(joints[:100]) + (f", ... ({len(joints)} in all)" if len(joints) > 100 else "")
    raise ValueError(f"no shipped joint-name mapping fits this skeleton (joints: {listed}); "
                     f"the nearest, {nearest!r}, {reasons[nearest]}; {MAPPING_HELP}")


def _kept(skeleton, body):
    """``body``, the detected ``Humanoid`` of ``skeleton``, kept with it (its lookups then worked out once)."""
    object.__setattr__(skeleton, "_humanoid", body)
    return body
