"""A small MJCF reader: XML with line numbers and MuJoCo's default-class resolution.

`character.py` turns the tree into a Character; this module only knows XML and MuJoCo's rules for
classes, so that every error can name the file, the element and its line.
"""

from __future__ import annotations

import math
import xml.parsers.expat
from dataclasses import dataclass, field

import numpy as np

from ..errors import CharacterError
from .rotations import quat_from_axis_angle, quat_from_z_to


@dataclass
class Element:
    tag: str
    attrib: dict
    line: int
    children: list = field(default_factory=list)
    parent: "Element | None" = None

    def where(self, path: str) -> str:
        name = self.attrib.get("name")
        label = f"<{self.tag} name='{name}'>" if name else f"<{self.tag}>"
        return f"{path}:{self.line}: {label}"


def parse_xml(path: str) -> Element:
    """Parse `path` into Elements that remember their line numbers."""
    parser = xml.parsers.expat.ParserCreate()
    stack: list[Element] = []
    root: list[Element] = []

    def start(tag, attrib):
        element = Element(tag, dict(attrib), parser.CurrentLineNumber, parent=stack[-1] if stack else None)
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
                if ancestor.tag == "body":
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
# Attributes per element: those we read, plus those that only affect rendering or MuJoCo's own solver.
ATTRIBUTES = {
    "mujoco": {"model"},
    "compiler": {"angle", "inertiafromgeom", "autolimits", "meshdir", "texturedir", "assetdir", "balanceinertia"},
    "option": {"timestep", "gravity", "integrator", "iterations", "solver", "tolerance", "cone", "impratio",
               "ls_iterations", "noslip_iterations", "jacobian", "density", "viscosity", "wind"},
    "flag": None,  # <option><flag .../>: MuJoCo solver switches
    "body": {"name", "pos", "quat", "axisangle", "zaxis", "childclass", "user"},
    "freejoint": {"name", "group", "align"},
    "joint": {"name", "type", "axis", "pos", "range", "limited", "armature", "damping", "stiffness", "class",
              "frictionloss", "ref", "springref", "solreflimit", "solimplimit", "margin", "group", "user",
              "actuatorfrcrange", "actuatorfrclimited"},
    "geom": {"name", "type", "size", "fromto", "pos", "quat", "axisangle", "zaxis", "density", "mass", "class",
             "rgba", "material", "group", "contype", "conaffinity", "condim", "friction", "solref", "solimp",
             "margin", "gap", "priority", "solmix", "user"},
    "inertial": {"pos", "quat", "mass", "diaginertia", "fullinertia"},
    "position": {"name", "joint", "kp", "kv", "forcerange", "forcelimited", "ctrlrange", "ctrllimited", "class",
                 "gear", "user", "group"},
    "motor": {"name", "joint", "gear", "ctrlrange", "ctrllimited", "forcerange", "forcelimited", "class",
              "user", "group"},
    "text": {"name", "data"},
    "numeric": {"name", "data", "size"},
}

class AttributeReader:
    """Attribute parsing of one MJCF file with errors that name the file, line and element."""

    def __init__(self, path: str):
        self.path = path
        self.angle_scale = math.pi / 180.0  # MuJoCo's default compiler angle unit is degrees

    def error(self, element: Element, message: str):
        return CharacterError(f"{element.where(self.path)}: {message}")

    def check_attributes(self, element: Element, attrs: dict):
        allowed = ATTRIBUTES.get(element.tag)
        if allowed is None:
            return
        for key in attrs:
            if key not in allowed:
                raise self.error(element, f"attribute '{key}' is not supported by warp-regail's MJCF subset")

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
        given = [k for k in ("quat", "axisangle", "zaxis", "euler", "xyaxes") if k in attrs]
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
            return quat_from_axis_angle(v[:3], v[3] * self.angle_scale)
        if key == "zaxis":
            return quat_from_z_to(self.floats(element, attrs, "zaxis", 3))
        raise self.error(element, f"orientation '{key}' is not supported (use quat, axisangle or zaxis)")
