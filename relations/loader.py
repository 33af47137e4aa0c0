"""Load and validate scene files (YAML).

Every problem in a file raises :class:`SceneError` naming the file, the key path
and what was expected. YAML is read with a safe loader that also refuses
aliases, so a few hundred bytes cannot expand into gigabytes, and keys given
twice in one mapping (YAML would keep the last one silently).
"""

from __future__ import annotations

import difflib
import math
import os
import re
from typing import Any

import numpy as np
import yaml

from relscene.relations.errors import SceneError
from relscene.relations.rotation import quat_wxyz_to_matrix, quat_xyzw_to_matrix, rpy_to_matrix
from relscene.relations.scene import GROUND_ID, Block, Scene, Uncertainty
from relscene.relations.tolerances import Tolerances
from relscene.relations.units import MAX_ANGLE_RAD, MAX_POSITION_M, MAX_SIZE_M, MAX_TOLERANCE_M, angle_hint, length_hint

MAX_FILE_BYTES = 64 * 2**20

SCENE_KEYS = ("name", "mu_max", "tolerance", "compliance", "uncertainty", "ground", "open_side", "access", "blocks")
OPEN_SIDES = ("+x", "-x", "+y", "-y")
ACCESS = ("door", "top")
BLOCK_KEYS = ("id", "size", "position", "quat_wxyz", "quat_xyzw", "rpy", "static", "mass", "uncertainty")
UNCERTAINTY_KEYS = ("position", "angle_deg")
# Standard deviations beyond these are units gone wrong (millimetres given as metres), not a camera.
MAX_POSITION_SD = 0.05  # m
MAX_ANGLE_SD = 10.0  # deg
GROUND_KEYS = ("z",)
ORIENTATION_KEYS = ("quat_wxyz", "quat_xyzw", "rpy")


class _NoAliasLoader(yaml.SafeLoader):
    """Safe loader that rejects anchors/aliases (alias bombs) outright."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(None, None, "aliases (*name) are not allowed in scene files", event.start_mark)
        return super().compose_node(parent, index)


def _fmt(value: Any) -> str:
    text = repr(value) if isinstance(value, str) else str(value)
    return text if len(text) <= 60 else text[:57] + "..."


class Checker:
    """Validates one file's data; every method raises SceneError(path, key, ...)."""

    def __init__(self, path: str):
        self.path = path

    def fail(self, key: str, message: str):
        raise SceneError(self.path, key, message)

    def mapping(self, value, key: str, allowed: tuple[str, ...]) -> dict:
        if not isinstance(value, dict):
            self.fail(key or "top level", f"expected a mapping, got {_fmt(value)}")
        for k in value:
            if not isinstance(k, str) or k not in allowed:
                near = difflib.get_close_matches(str(k), allowed, n=1)
                hint = f" (did you mean '{near[0]}'?)" if near else f" (allowed: {', '.join(allowed)})"
                self.fail(f"{key}.{k}" if key else str(k), f"unknown key{hint}")
        return value

    def number(self, value, key: str, *, positive=False, nonnegative=False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(key, f"expected a number, got {_fmt(value)}")
        x = float(value)
        if not math.isfinite(x):
            self.fail(key, f"expected a finite number, got {_fmt(value)}")
        if positive and x <= 0:
            self.fail(key, f"expected a positive number, got {_fmt(value)}")
        if nonnegative and x < 0:
            self.fail(key, f"expected a number >= 0, got {_fmt(value)}")
        return x

    def vector(self, value, key: str, n: int, what: str = "numbers", positive=False) -> np.ndarray:
        expected = f"expected {n} {'positive ' if positive else ''}{what}"
        ok = isinstance(value, list) and len(value) == n
        ok = ok and all(not isinstance(v, bool) and isinstance(v, (int, float)) for v in value)
        if ok:
            arr = np.array(value, dtype=float)
            ok = bool(np.all(np.isfinite(arr))) and (not positive or bool(np.all(arr > 0)))
        if not ok:
            self.fail(key, f"{expected}, got {_fmt(value)}")
        return arr

    def bounded(self, arr: np.ndarray, raw, key: str, bound: float, hint: str) -> np.ndarray:
        """arr, refused with a unit hint when an entry's magnitude exceeds bound (relations.units)."""
        if np.any(np.abs(arr) > bound):
            self.fail(key, f"expected magnitudes up to {bound:g} ({hint}), got {_fmt(raw)}")
        return arr

    def boolean(self, value, key: str) -> bool:
        if not isinstance(value, bool):
            self.fail(key, f"expected true or false, got {_fmt(value)}")
        return value


def _orientation(c: Checker, raw: dict, key: str) -> np.ndarray:
    given = [k for k in ORIENTATION_KEYS if k in raw]
    if len(given) > 1:
        c.fail(f"{key}.{given[1]}", f"give one orientation key at most, got {' and '.join(given)}")
    if not given:
        return np.eye(3)
    k = given[0]
    if k == "rpy":
        rpy = c.vector(raw[k], f"{key}.rpy", 3, "angles in radians")
        return rpy_to_matrix(c.bounded(rpy, raw[k], f"{key}.rpy", MAX_ANGLE_RAD, angle_hint()))
    q = c.vector(raw[k], f"{key}.{k}", 4)
    if np.linalg.norm(q) < 1e-9:
        c.fail(f"{key}.{k}", f"expected a non-zero quaternion, got {_fmt(raw[k])}")
    return quat_wxyz_to_matrix(q) if k == "quat_wxyz" else quat_xyzw_to_matrix(q)


def _uncertainty(c: Checker, raw, key: str) -> Uncertainty:
    """{position: metres, angle_deg: degrees}, standard deviations >= 0; a missing one is 0."""
    c.mapping(raw, key, UNCERTAINTY_KEYS)
    if not raw:
        c.fail(key, "expected position (m) and/or angle_deg (deg)")
    pos = c.number(raw.get("position", 0.0), f"{key}.position", nonnegative=True)
    ang = c.number(raw.get("angle_deg", 0.0), f"{key}.angle_deg", nonnegative=True)
    if pos > MAX_POSITION_SD:
        c.fail(f"{key}.position", f"expected a standard deviation in metres up to {MAX_POSITION_SD:g}, got {_fmt(raw['position'])}")
    if ang > MAX_ANGLE_SD:
        c.fail(f"{key}.angle_deg", f"expected a standard deviation in degrees up to {MAX_ANGLE_SD:g}, got {_fmt(raw['angle_deg'])}")
    return Uncertainty(pos, ang)


def _block(c: Checker, raw, index: int) -> Block:
    key = f"blocks[{index}]"
    c.mapping(raw, key, BLOCK_KEYS)
    for required in ("id", "size", "position"):
        if required not in raw:
            c.fail(f"{key}.{required}", "missing")
    bid = raw["id"]
    if isinstance(bid, bool) or not isinstance(bid, (str, int)) or (isinstance(bid, str) and not bid.strip()):
        c.fail(f"{key}.id", f"expected a non-empty string or an integer, got {_fmt(bid)}")
    bid = str(bid)
    if bid == GROUND_ID:
        c.fail(f"{key}.id", f"'{GROUND_ID}' is reserved for the flat ground")
    size = c.vector(raw["size"], f"{key}.size", 3, positive=True)
    c.bounded(size, raw["size"], f"{key}.size", MAX_SIZE_M, length_hint(MAX_SIZE_M))
    position = c.vector(raw["position"], f"{key}.position", 3)
    c.bounded(position, raw["position"], f"{key}.position", MAX_POSITION_M, length_hint(MAX_POSITION_M))
    R = _orientation(c, raw, key)
    static = c.boolean(raw.get("static", False), f"{key}.static")
    mass = c.number(raw["mass"], f"{key}.mass", positive=True) if raw.get("mass") is not None else None
    unc = _uncertainty(c, raw["uncertainty"], f"{key}.uncertainty") if "uncertainty" in raw else None
    return Block(bid, size, R, position, static, mass, unc)


def scene_from_data(data, path: str = "<scene>") -> Scene:
    """Validate parsed YAML data and build the Scene; raises SceneError."""
    c = Checker(path)
    if data is None:
        c.fail("", "empty file: expected a mapping with a 'blocks' list")
    c.mapping(data, "", SCENE_KEYS)
    if "blocks" not in data:
        c.fail("blocks", "missing: expected a list of blocks")
    raw_blocks = data["blocks"]
    if not isinstance(raw_blocks, list) or not raw_blocks:
        c.fail("blocks", f"expected a non-empty list of blocks, got {_fmt(raw_blocks)}")
    blocks = [_block(c, raw, i) for i, raw in enumerate(raw_blocks)]
    seen: dict[str, int] = {}
    for i, b in enumerate(blocks):
        if b.id in seen:
            c.fail(f"blocks[{i}].id", f"duplicate id '{b.id}' (also blocks[{seen[b.id]}])")
        seen[b.id] = i

    name = data.get("name", os.path.splitext(os.path.basename(path))[0])
    if isinstance(name, bool) or not isinstance(name, (str, int, float)):
        c.fail("name", f"expected a string, got {_fmt(name)}")
    mu_max = c.number(data.get("mu_max", 0.5), "mu_max", positive=True)
    tolerance = c.number(data.get("tolerance", 0.002), "tolerance", nonnegative=True)
    c.bounded(np.array([tolerance]), data.get("tolerance"), "tolerance", MAX_TOLERANCE_M, length_hint(MAX_TOLERANCE_M))
    compliance = data.get("compliance")
    if compliance is not None:
        compliance = c.number(compliance, "compliance", positive=True)
    uncertainty = _uncertainty(c, data["uncertainty"], "uncertainty") if "uncertainty" in data else None
    ground_z: float | None = 0.0
    if "ground" in data:
        g = data["ground"]
        if g is None or (isinstance(g, str) and g.lower() == "none"):
            ground_z = None
        else:
            c.mapping(g, "ground", GROUND_KEYS)
            ground_z = c.number(g.get("z", 0.0), "ground.z")
            c.bounded(np.array([ground_z]), g.get("z"), "ground.z", MAX_POSITION_M, length_hint(MAX_POSITION_M))
    open_side = data.get("open_side")
    if open_side is not None and open_side not in OPEN_SIDES:
        c.fail("open_side", f"expected one of {', '.join(OPEN_SIDES)}, got {_fmt(open_side)}")
    access = data.get("access")
    if access is not None:
        if not isinstance(access, list) or not access or any(a not in ACCESS for a in access) or len(set(access)) != len(access):
            c.fail("access", f"expected a non-empty list of distinct corridors from {', '.join(ACCESS)}, got {_fmt(access)}")
        if "door" in access and open_side is None:
            c.fail("access", "the door corridor needs the scene's open_side")
        access = tuple(a for a in ACCESS if a in access)
    return Scene(
        blocks=tuple(blocks),
        open_side=open_side,
        access=access,
        compliance=compliance,
        uncertainty=uncertainty,
        ground_z=ground_z,
        mu_max=mu_max,
        tolerances=Tolerances(distance=tolerance),
        name=str(name),
        source=str(path),
    )


# YAML 1.1 reads a float with an exponent and no point (2e-3, 1E-17, as printf's %g writes them) as a string;
# YAML 1.2 reads it as a number, and so do these loaders.
_EXPONENT_FLOAT = re.compile(r"^[-+]?[0-9]+[eE][-+]?[0-9]+$")


def _with_exponent_floats(loader):
    """A subclass of the loader that also reads 2e-3 as a float."""
    cls = type(loader.__name__ + "Exp", (loader,), {})
    cls.add_implicit_resolver("tag:yaml.org,2002:float", _EXPONENT_FLOAT, list("-+0123456789"))
    return cls


_NoAliasLoader = _with_exponent_floats(_NoAliasLoader)
_FAST_LOADER = getattr(yaml, "CSafeLoader", None)  # libyaml: a 2000-carton scene in 0.2 s instead of 4 s
_FAST_LOADER = _FAST_LOADER and _with_exponent_floats(_FAST_LOADER)


def _key_path(frames: list) -> str:
    """The key path (``blocks[0].position``) of the node the open collections lead to."""
    parts = [f"[{f[1]}]" if f[0] == "seq" else "." + str(f[3]) for f in frames]
    return "".join(parts).lstrip(".")


def _check_events(events, path: str) -> None:
    """Refuse aliases and keys given twice in one mapping, from the parser's events.

    A frame per open collection: ``["seq", index]`` or ``["map", keys seen, expecting a key, current key]``.
    """
    frames: list = []

    def node_done():
        if frames:
            top = frames[-1]
            if top[0] == "seq":
                top[1] += 1
            else:
                top[2] = not top[2]

    for event in events:
        if isinstance(event, yaml.AliasEvent):
            raise yaml.composer.ComposerError(None, None, "aliases (*name) are not allowed in scene files", event.start_mark)
        if isinstance(event, (yaml.ScalarEvent, yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            top = frames[-1] if frames else None
            if top is not None and top[0] == "map" and top[2]:
                key = event.value if isinstance(event, yaml.ScalarEvent) else None  # a collection as key: not compared
                if key is not None and key in top[1]:
                    mark = event.start_mark
                    raise SceneError(
                        path,
                        _key_path(frames[:-1] + [[*top[:3], key]]),
                        f"duplicate key (line {mark.line + 1}, column {mark.column + 1}): give each key once",
                    )
                top[1].add(key)
                top[3] = key
            if isinstance(event, yaml.ScalarEvent):
                node_done()
            else:
                frames.append(["seq", 0] if isinstance(event, yaml.SequenceStartEvent) else ["map", set(), True, None])
        elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            frames.pop()
            node_done()


def parse_yaml(text: str, path: str):
    """Parse YAML text safely (no tags beyond the standard ones, no aliases, no key twice)."""
    try:
        loader = _NoAliasLoader if _FAST_LOADER is None else _FAST_LOADER
        _check_events(yaml.parse(text, Loader=loader), path)  # libyaml composes in C: aliases are refused here first
        return yaml.load(text, Loader=loader)  # noqa: S506 - a SafeLoader (subclass) or libyaml's
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "YAML"
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise SceneError(path, where, f"invalid YAML: {problem}") from None


def read_text(path: str) -> str:
    """Read a (small) text file, turning OS errors into SceneError."""
    try:
        if os.path.getsize(path) > MAX_FILE_BYTES:
            raise SceneError(path, "", f"file larger than {MAX_FILE_BYTES // 2**20} MiB")
        with open(path, encoding="utf-8") as f:
            return f.read()
    except FileNotFoundError:
        raise SceneError(path, "", "no such file") from None
    except IsADirectoryError:
        raise SceneError(path, "", "is a directory, expected a scene file") from None
    except UnicodeDecodeError:
        raise SceneError(path, "", "not a UTF-8 text file") from None
    except OSError as exc:
        raise SceneError(path, "", exc.strerror or str(exc)) from None


def load_scene(path: str) -> Scene:
    """Load a scene file; raises SceneError with file, key and expectation."""
    path = str(path)
    return scene_from_data(parse_yaml(read_text(path), path), path)


def stable_number(x: float) -> float:
    """A float rounded for stable text output (9 decimals; -0.0 becomes 0.0)."""
    return float(round(float(x), 9)) + 0.0


def scene_to_data(scene: Scene) -> dict:
    """The scene as the YAML file's data (orientation as quat_wxyz); load(dump(s)) == s."""
    from relscene.relations.rotation import matrix_to_quat_wxyz

    blocks = []
    for b in scene.blocks:
        raw = {"id": b.id, "size": [stable_number(v) for v in b.size], "position": [stable_number(v) for v in b.p_WB]}
        if not np.allclose(b.R_WB, np.eye(3), atol=1e-12):
            raw["quat_wxyz"] = [stable_number(v) for v in matrix_to_quat_wxyz(b.R_WB)]
        if b.static:
            raw["static"] = True
        if b.mass is not None:
            raw["mass"] = stable_number(b.mass)
        if b.uncertainty is not None:
            raw["uncertainty"] = _uncertainty_data(b.uncertainty)
        blocks.append(raw)
    return {
        "name": scene.name,
        "mu_max": stable_number(scene.mu_max),
        "tolerance": stable_number(scene.tolerances.distance),
        **({"compliance": float(scene.compliance)} if scene.compliance else {}),
        **({"uncertainty": _uncertainty_data(scene.uncertainty)} if scene.uncertainty is not None else {}),
        "ground": "none" if scene.ground_z is None else {"z": stable_number(scene.ground_z)},
        **({"open_side": scene.open_side} if scene.open_side else {}),
        **({"access": list(scene.access)} if scene.access is not None else {}),
        "blocks": blocks,
    }


def _uncertainty_data(u: Uncertainty) -> dict:
    return {"position": stable_number(u.position), "angle_deg": stable_number(u.angle_deg)}


def dump_scene(scene: Scene) -> str:
    """YAML text of a scene, one block per line."""
    data = scene_to_data(scene)
    head = {k: v for k, v in data.items() if k != "blocks"}
    text = yaml.safe_dump(head, sort_keys=False, default_flow_style=None)
    lines = ["blocks:"] + [
        "  - " + yaml.safe_dump(b, sort_keys=False, default_flow_style=True, width=10**6).strip() for b in data["blocks"]
    ]
    return text + "\n".join(lines) + "\n"
