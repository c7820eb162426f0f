"""The retargeter's controls: one set of keys for a settings file (TOML or JSON, ``--settings``),
the command line's options and the keyword arguments of ``mocap.retarget.retarget`` and
``mocap.ops.retarget``.

- ``pelvis_scale``: ``{horizontal, vertical}``, each 0 to 10 (default 1), on top of the legs'
  ratio: the pelvis travels ``horizontal`` times as far from where it starts, and rises and falls
  ``vertical`` times as much about its median height (Unreal's Scale Horizontal / Vertical).
- ``chain_modes``: ``{chain: mode}`` over ``CHAINS``, how the rotations of a chain's joints
  transfer (``MODES``, after Unreal's IK Retargeter FK chain Rotation Mode):

  - ``one_to_one``: each joint with a counterpart (by role, or by name between skeletons of one
    convention) turns in world space as it does; a joint without one keeps its rest pose under
    its parent (Unreal: extra target bones remain at their reference pose);
  - ``interpolated``: as ``one_to_one``, and a joint without a counterpart between two that have
    one takes the share of the turn between them that its distance along the chain's rest length
    gives it (Unreal: rotations sampled at the same normalised distance along the chain); in a
    leg, a joint between the pelvis and the hip (CMU's LHipJoint) where the source's thigh hangs
    rigidly from its pelvis turns instead as the target's own capture turns it (see ``direction``);
  - ``direction`` (spine and neck only): as ``interpolated``, then, where no joint between the
    chain's ends has a counterpart, those joints bend (FABRIK) so that the chain's end lies from
    its start in the source's direction at the target chain's own span, the end keeping its world
    orientation (Unreal's Match Chain): the chest points from the pelvis as the source's does
    however either skeleton splits its spine. Where the source's chain is one rigid bone (PyMO's
    chest fixed to its hips: its direction tells nothing of a bend), those joints instead bend as
    the target skeleton's own capture (``--to REF``'s frames) bends them for the chain's turn.

  Defaults: ``direction`` for the spine and neck, ``interpolated`` for the limbs.
- ``goal_blend``: ``{effector: share}`` over ``GOALS``, 0 to 1 (default 0): IK goals for the
  hands and feet at that share of the way from where the target's own proportions put them
  (0) to the source's world positions mapped as the pelvis's path is (1: scaled about the
  floor by the legs' ratio, carried with the pelvis; Unreal's Blend to Source). A foot with a
  goal follows it instead of being planted.
- ``plant_feet``: true, false, or ``{foot: bool}``: keep a foot on the ground as the source's is
  during its contacts, the slide new proportions bring taken out (``mocap.retarget_feet``).
"""

from dataclasses import dataclass, field

CHAINS = ("spine", "neck", "left_arm", "right_arm", "left_leg", "right_leg")
MODES = ("one_to_one", "interpolated", "direction")
TRUNK = ("spine", "neck")  # the chains ``direction`` applies to
GOALS = ("left_hand", "right_hand", "left_foot", "right_foot")
FEET = ("left_foot", "right_foot")
PELVIS = ("horizontal", "vertical")
PELVIS_RANGE = (0.0, 10.0)
KEYS = ("pelvis_scale", "chain_modes", "goal_blend", "plant_feet")  # what a settings file may hold


@dataclass(frozen=True)
class Settings:
    """The controls resolved, every entry present (see the module docstring)."""

    pelvis_scale: dict = field(default_factory=lambda: dict.fromkeys(PELVIS, 1.0))
    chain_modes: dict = field(default_factory=lambda: {c: "direction" if c in TRUNK else "interpolated" for c in CHAINS})
    goal_blend: dict = field(default_factory=lambda: dict.fromkeys(GOALS, 0.0))
    plant_feet: dict = field(default_factory=lambda: dict.fromkeys(FEET, True))

    def planted(self):
        """The feet planted: asked for, and without a goal of their own."""
        return tuple(f for f in FEET if self.plant_feet[f] and self.goal_blend[f] == 0.0)


def _entries(key, value, names):
    """``value`` as a dict over ``names`` (``ValueError`` naming ``key`` and the entry)."""
    if not isinstance(value, dict):
        raise ValueError(f"{key}: expected a table of {', '.join(names)}, found {value!r}")
    for name in value:
        if name not in names:
            raise ValueError(f"{key}: unknown entry {name!r}; entries are {', '.join(names)}")
    return value


def _number(key, name, value, lo, hi):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
        raise ValueError(f"{key}.{name}: expected a number from {lo:g} to {hi:g}, found {value!r}")
    return float(value)


def settings(pelvis_scale=None, chain_modes=None, goal_blend=None, plant_feet=None):
    """The ``Settings`` the given controls make (None: the default), checked: ``ValueError``
    with one line naming the key, the entry and what it may be."""
    out = Settings()
    for name, value in _entries("pelvis_scale", pelvis_scale or {}, PELVIS).items():
        out.pelvis_scale[name] = _number("pelvis_scale", name, value, *PELVIS_RANGE)
    for name, value in _entries("chain_modes", chain_modes or {}, CHAINS).items():
        allowed = MODES if name in TRUNK else tuple(m for m in MODES if m != "direction")
        if value not in allowed:
            raise ValueError(f"chain_modes.{name}: expected one of {', '.join(allowed)}, found {value!r}"
                             + (" (direction is for the spine and neck)" if value == "direction" else ""))
        out.chain_modes[name] = value
    for name, value in _entries("goal_blend", goal_blend or {}, GOALS).items():
        out.goal_blend[name] = _number("goal_blend", name, value, 0.0, 1.0)
    if isinstance(plant_feet, bool):
        plant_feet = dict.fromkeys(FEET, plant_feet)
    for name, value in _entries("plant_feet", plant_feet or {}, FEET).items():
        if not isinstance(value, bool):
            raise ValueError(f"plant_feet.{name}: expected true or false, found {value!r}")
        out.plant_feet[name] = value
    return out


def read(path):
    """``{key: value}`` of a settings file (TOML, or JSON by its suffix), its keys checked
    against ``KEYS`` and its values by ``settings`` (errors name the file)."""
    from mocap.files import read_table

    data = read_table(path)
    for key in data:
        if key not in KEYS:
            raise ValueError(f"{path}: unknown setting {key!r}; settings are {', '.join(KEYS)}")
    try:
        settings(**data)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
    return data


def merged(given, overrides):
    """``given`` (a settings file's ``{key: value}``) with ``overrides`` (options not None) over
    it, entry by entry for tables."""
    out = dict(given)
    for key, value in overrides.items():
        if value is None:
            continue
        if key == "plant_feet" and isinstance(out.get(key), bool):  # (a file's true or false, as a table)
            out[key] = dict.fromkeys(FEET, out[key])
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = {**out[key], **value}
        else:
            out[key] = value
    return out
