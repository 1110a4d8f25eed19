"""A small MJCF reader: XML with line numbers and MuJoCo's default-class resolution.

`character.py` turns the tree into a Character; this module only knows XML and MuJoCo's rules for
classes, so that every error can name the file, the element and its line.
"""

from __future__ import annotations

import math
import os
import xml.parsers.expat
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from ..errors import CharacterError
from .rotations import matrix_to_quat, quat_from_axis_angle, quat_from_z_to, quat_multiply, quat_to_matrix


@dataclass
class Element:
    tag: str
    attrib: dict
    line: int
    children: list = field(default_factory=list)
    parent: "Element | None" = None
    file: str = ""  # the file the element was read from (an <include>d one, or the main file)

    def where(self, path: str) -> str:
        name = self.attrib.get("name")
        label = f"<{self.tag} name='{name}'>" if name else f"<{self.tag}>"
        return f"{self.file or path}:{self.line}: {label}"


def parse_xml(path: str) -> Element:
    """Parse `path` into Elements that remember their file and line; each `<include file=.../>` is
    replaced by the children of the included file's <mujoco> (its path relative to the main file's
    directory, as MuJoCo resolves it)."""
    root = _parse_one(path)
    _expand_includes(root, os.path.dirname(path), (os.path.abspath(path),))
    return root


def _expand_includes(element: Element, base: str, chain: tuple):
    expanded = []
    for child in element.children:
        if child.tag != "include":
            _expand_includes(child, base, chain)
            expanded.append(child)
            continue
        if "file" not in child.attrib:
            raise CharacterError(f"{child.where('')}: <include> needs a file attribute")
        target = os.path.join(base, child.attrib["file"])
        if os.path.abspath(target) in chain:
            raise CharacterError(f"{child.where('')}: includes {child.attrib['file']} again (an include cycle)")
        if not os.path.exists(target):
            raise CharacterError(f"{child.where('')}: included file {target} not found (paths are relative to the main file's directory)")
        included = _parse_one(target)
        _expand_includes(included, base, chain + (os.path.abspath(target),))
        for grandchild in included.children:
            grandchild.parent = element
            expanded.append(grandchild)
    element.children = expanded


def _parse_one(path: str) -> Element:
    parser = xml.parsers.expat.ParserCreate()
    stack: list[Element] = []
    root: list[Element] = []

    def start(tag, attrib):
        element = Element(tag, dict(attrib), parser.CurrentLineNumber, parent=stack[-1] if stack else None, file=path)
        if stack:
            stack[-1].children.append(element)
        else:
            root.append(element)
        stack.append(element)

    def end(tag):
        stack.pop()

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    try:
        with open(path, "rb") as f:
            parser.ParseFile(f)
    except FileNotFoundError:
        raise CharacterError(f"{path}: no such character file") from None
    except xml.parsers.expat.ExpatError as error:
        raise CharacterError(f"{path}:{error.lineno}: not well-formed XML ({xml.parsers.expat.ErrorString(error.code)})") from None
    if root[0].tag != "mujoco":
        raise CharacterError(f"{path}:{root[0].line}: root element is <{root[0].tag}>, expected <mujoco>")
    return root[0]


class Defaults:
    """MuJoCo default classes: `main` at the top, nested classes inherit from their parent."""

    def __init__(self, mujoco: Element, path: str):
        self.path = path
        self.classes: dict[str, dict[str, dict]] = {}
        for element in mujoco.children:
            if element.tag == "default":
                self._add(element, "main", {})
        self.classes.setdefault("main", {})

    def _add(self, element: Element, name: str, inherited: dict):
        if name in self.classes:
            raise CharacterError(f"{element.where(self.path)}: default class '{name}' defined twice")
        values = {tag: dict(attrs) for tag, attrs in inherited.items()}
        for child in element.children:
            if child.tag != "default":
                values.setdefault(child.tag, {}).update(child.attrib)
        self.classes[name] = values
        for child in element.children:
            if child.tag == "default":
                if "class" not in child.attrib:
                    raise CharacterError(f"{child.where(self.path)}: nested <default> needs a class name")
                self._add(child, child.attrib["class"], values)

    def attributes(self, element: Element, tag: str | None = None) -> dict:
        """The element's attributes over its class defaults (explicit class, else the nearest childclass)."""
        name = element.attrib.get("class")
        if name is None:
            ancestor = element.parent
            while ancestor is not None and name is None:
                if ancestor.tag in ("body", "frame"):
                    name = ancestor.attrib.get("childclass")
                ancestor = ancestor.parent
        name = name or "main"
        if name not in self.classes:
            raise CharacterError(f"{element.where(self.path)}: unknown default class '{name}'")
        merged = dict(self.classes[name].get(tag or element.tag, {}))
        merged.update(element.attrib)
        merged.pop("class", None)
        return merged


# Elements that carry nothing for the simulation (rendering, sensors, keyframes): read past them.
IGNORED = {"visual", "statistic", "size", "asset", "light", "camera", "site", "sensor", "keyframe", "extension"}
# Elements outside the subset, with what to do instead (the rejection names the element and its line).
UNSUPPORTED = {
    "tendon": "tendons are not simulated: remove <tendon> (and actuators on tendons), or `train.py convert` the file "
              "(it leaves them out); couple joints in the policy instead",
    "equality": "equality constraints are not simulated: remove <equality> (weld bodies by giving them no joint), or "
                "`train.py convert` the file (it leaves them out)",
    "flexcomp": "deformables are not simulated: remove the element",
    "deformable": "deformables are not simulated: remove the element",
    "composite": "composites are not simulated: remove the element",
}
# Of those, what `train.py convert` may leave out: they only constrain motion (FK, H and C stay the file's).
DROPPABLE = {"tendon": "tendons are not simulated", "equality": "equality constraints are not simulated"}
ORIENTATIONS = ("quat", "axisangle", "zaxis", "euler", "xyaxes")
_POSE = {"pos", *ORIENTATIONS}
# Attributes per element: those we read, plus those that only affect rendering or MuJoCo's own solver.
ATTRIBUTES = {
    "mujoco": {"model"},
    "compiler": {"angle", "inertiafromgeom", "autolimits", "meshdir", "texturedir", "assetdir", "balanceinertia",
                 "eulerseq", "discardvisual", "strippath"},
    "option": {"timestep", "gravity", "integrator", "iterations", "solver", "tolerance", "cone", "impratio",
               "ls_iterations", "noslip_iterations", "jacobian", "density", "viscosity", "wind"},
    "flag": None,  # <option><flag .../>: MuJoCo solver switches
    "body": {"name", "childclass", "user"} | _POSE,
    "frame": {"name", "childclass"} | _POSE,
    "freejoint": {"name", "group", "align"},
    "joint": {"name", "type", "axis", "pos", "range", "limited", "armature", "damping", "stiffness", "class",
              "frictionloss", "ref", "springref", "solreflimit", "solimplimit", "margin", "group", "user",
              "actuatorfrcrange", "actuatorfrclimited"},
    "geom": {"name", "type", "size", "fromto", "density", "mass", "class", "rgba", "material", "group", "contype",
             "conaffinity", "condim", "friction", "solref", "solimp", "margin", "gap", "priority", "solmix", "user",
             "mesh"} | _POSE,
    "inertial": {"mass", "diaginertia", "fullinertia"} | _POSE,
    "position": {"name", "joint", "tendon", "kp", "kv", "forcerange", "forcelimited", "ctrlrange", "ctrllimited", "class",
                 "gear", "user", "group"},
    "velocity": {"name", "joint", "tendon", "kv", "forcerange", "forcelimited", "ctrlrange", "ctrllimited", "class",
                 "gear", "user", "group"},
    "motor": {"name", "joint", "tendon", "gear", "ctrlrange", "ctrllimited", "forcerange", "forcelimited", "class",
              "user", "group"},
    "general": {"name", "joint", "tendon", "gear", "ctrlrange", "ctrllimited", "forcerange", "forcelimited", "class", "user",
                "group", "gaintype", "biastype", "gainprm", "biasprm", "dyntype"},
    "exclude": {"name", "body1", "body2"},
    "text": {"name", "data"},
    "numeric": {"name", "data", "size"},
}


class AttributeReader:
    """Attribute parsing of one MJCF file with errors that name the file, line and element. Problems are
    collected (`collecting`) so that one run reports all of them; `warnings` are what was read with a
    stated default or approximation."""

    def __init__(self, path: str):
        self.path = path
        self.angle_scale = math.pi / 180.0  # MuJoCo's default compiler angle unit is degrees
        self.euler_sequence = "xyz"  # MuJoCo's default compiler eulerseq
        self.problems: list[str] = []
        self.warnings: list[str] = []

    def error(self, element: Element, message: str):
        return CharacterError(f"{element.where(self.path)}: {message}")

    def warn(self, element: Element, message: str):
        self.warnings.append(f"{element.where(self.path)}: {message}")

    @contextmanager
    def collecting(self):
        """Record a CharacterError raised inside the block as one problem and carry on after it."""
        try:
            yield
        except CharacterError as error:
            self.problems.extend(error.problems)

    def raise_problems(self):
        if self.problems:
            count = len(self.problems)
            summary = f"{self.path}: {count} problem{'s' if count > 1 else ''} (all listed, fix them in one go)"
            raise CharacterError("\n".join([summary] + [f"  {p}" for p in self.problems]), self.problems)

    def check_attributes(self, element: Element, attrs: dict):
        allowed = ATTRIBUTES.get(element.tag)
        unknown = [key for key in attrs if allowed is not None and key not in allowed]
        if unknown:
            names = ", ".join(f"'{key}'" for key in unknown)
            self.problems.append(f"{element.where(self.path)}: attribute{'s' if len(unknown) > 1 else ''} {names} "
                                 "not supported by warp-regail's MJCF subset (remove it)")

    def floats(self, element: Element, attrs: dict, key: str, count: int | None = None, default=None):
        if key not in attrs:
            if default is None:
                raise self.error(element, f"missing attribute '{key}'")
            return np.array(default, dtype=float)
        try:
            values = np.array([float(v) for v in attrs[key].split()], dtype=float)
        except ValueError:
            raise self.error(element, f"attribute {key}='{attrs[key]}' is not a list of numbers") from None
        if count is not None and len(values) != count:
            raise self.error(element, f"attribute {key}='{attrs[key]}' needs {count} numbers, got {len(values)}")
        if not np.all(np.isfinite(values)):
            raise self.error(element, f"attribute {key}='{attrs[key]}' is not finite")
        return values

    def orientation(self, element: Element, attrs: dict) -> np.ndarray:
        """quat, axisangle, zaxis, euler (compiler eulerseq: lower case about moving axes, upper case about
        fixed ones) or xyaxes, as MuJoCo's compiler turns them into a unit quaternion (w, x, y, z)."""
        given = [k for k in ORIENTATIONS if k in attrs]
        if len(given) > 1:
            raise self.error(element, f"orientation given twice ({', '.join(given)})")
        if not given:
            return np.array([1.0, 0.0, 0.0, 0.0])
        key = given[0]
        if key == "quat":
            q = self.floats(element, attrs, "quat", 4)
            norm = np.linalg.norm(q)
            if norm < 1e-12:
                raise self.error(element, "quat has zero length")
            return q / norm
        if key == "axisangle":
            v = self.floats(element, attrs, "axisangle", 4)
            if np.linalg.norm(v[:3]) < 1e-12:
                raise self.error(element, "axisangle has a zero axis")
            return quat_from_axis_angle(v[:3], v[3] * self.angle_scale)
        if key == "zaxis":
            z = self.floats(element, attrs, "zaxis", 3)
            if np.linalg.norm(z) < 1e-12:
                raise self.error(element, "zaxis has zero length")
            return quat_from_z_to(z)
        if key == "euler":
            q = np.array([1.0, 0.0, 0.0, 0.0])
            for axis, angle in zip(self.euler_sequence, self.floats(element, attrs, "euler", 3) * self.angle_scale):
                rotation = quat_from_axis_angle(np.eye(3)["xyz".index(axis.lower())], angle)
                q = quat_multiply(q, rotation) if axis.islower() else quat_multiply(rotation, q)
            return q
        values = self.floats(element, attrs, "xyaxes", 6)
        x, y = values[:3], values[3:]
        if np.linalg.norm(x) < 1e-12:
            raise self.error(element, "xyaxes has a zero x axis")
        x = x / np.linalg.norm(x)
        y = y - x * np.dot(x, y)
        if np.linalg.norm(y) < 1e-12:
            raise self.error(element, "xyaxes: the y axis is parallel to the x axis")
        y = y / np.linalg.norm(y)
        return matrix_to_quat(np.stack([x, y, np.cross(x, y)], axis=1))

    def set_compiler(self, element: Element):
        angle = element.attrib.get("angle", "degree")
        if angle not in ("degree", "radian"):
            raise self.error(element, f"angle='{angle}' must be degree or radian")
        self.angle_scale = 1.0 if angle == "radian" else math.pi / 180.0
        sequence = element.attrib.get("eulerseq", "xyz")
        if len(sequence) != 3 or any(c not in "xyzXYZ" for c in sequence):
            raise self.error(element, f"eulerseq='{sequence}' must be three of x, y, z (X, Y, Z: fixed axes)")
        self.euler_sequence = sequence

    def flatten_frames(self, element: Element, defaults) -> None:
        """Replace every <frame> below `element` by its children, its pose composed into theirs (bodies and
        geoms get explicit pos and quat; a geom's fromto is moved), its childclass passed on."""
        children = []
        for child in element.children:
            if child.tag != "frame":
                self.flatten_frames(child, defaults)
                children.append(child)
                continue
            with self.collecting():
                self.check_attributes(child, child.attrib)
                self.flatten_frames(child, defaults)
                pos, quat = self.floats(child, child.attrib, "pos", 3, [0, 0, 0]), self.orientation(child, child.attrib)
                rotation = quat_to_matrix(quat)
                for inner in child.children:
                    if inner.tag == "joint":
                        raise self.error(inner, "a joint inside a <frame>: MuJoCo allows none; move it into the body")
                    if inner.tag in ("body", "geom"):
                        attrs = defaults.attributes(inner)
                        if inner.tag == "geom" and "fromto" in attrs:
                            ends = self.floats(inner, attrs, "fromto", 6).reshape(2, 3) @ rotation.T + pos
                            inner.attrib["fromto"] = " ".join(repr(float(v)) for v in ends.ravel())
                        else:
                            inner_pos = pos + rotation @ self.floats(inner, attrs, "pos", 3, [0, 0, 0])
                            inner_quat = quat_multiply(quat, self.orientation(inner, attrs))
                            for key in ORIENTATIONS:
                                inner.attrib.pop(key, None)
                            inner.attrib["pos"] = " ".join(repr(float(v)) for v in inner_pos)
                            inner.attrib["quat"] = " ".join(repr(float(v)) for v in inner_quat)
                    if "childclass" in child.attrib:
                        inner.attrib.setdefault("childclass" if inner.tag == "body" else "class", child.attrib["childclass"])
                    inner.parent = element
                    children.append(inner)
        element.children = children
