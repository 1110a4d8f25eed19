"""Reading a character: a bundled name or an MJCF file -> `Character` (the subset in character.py's
docstring), rejecting anything else with the file, line and element named."""

from __future__ import annotations

import math
import os

import numpy as np

from .character import CHARACTER_DIR, SHAPES, Character, Joint, Link, Shape, shape_mass_from_given, shape_mass_inertia
from .mjcf import IGNORED, AttributeReader, CharacterError, Defaults, Element, parse_xml
from .rotations import quat_from_z_to, quat_to_matrix


def character_path(name_or_path: str) -> str:
    """A bundled character name ('humanoid') or a path to an MJCF file."""
    if os.path.sep in name_or_path or name_or_path.endswith(".xml") or os.path.exists(name_or_path):
        return name_or_path
    path = os.path.join(CHARACTER_DIR, name_or_path + ".xml")
    if not os.path.exists(path):
        bundled = sorted(f[:-4] for f in os.listdir(CHARACTER_DIR) if f.endswith(".xml"))
        raise CharacterError(f"unknown character '{name_or_path}' (bundled: {', '.join(bundled)}; or give a .xml path)")
    return path


def load_character(name_or_path: str) -> Character:
    path = character_path(name_or_path)
    return MjcfReader(path).read()


class MjcfReader(AttributeReader):
    """One MJCF file -> Character: bodies, joints, geoms, inertia, actuators, custom fields."""

    def __init__(self, path: str):
        super().__init__(path)
        self.root = parse_xml(path)
        self.defaults = Defaults(self.root, path)
        self.inertia_from_geom = "auto"
        self.links: list[Link] = []
        self.joints: list[Joint] = []
        self.shapes: list[Shape] = []
        self.hinges: dict[str, tuple[int, int, Element]] = {}  # hinge name -> (joint, dof within joint, element)
        self.num_dofs = 0

    # -- top level
    def read(self) -> Character:
        worldbody = None
        actuators: list[Element] = []
        custom: list[Element] = []
        timestep, gravity = 1.0 / 240.0, np.array([0.0, 0.0, -9.81])
        for element in self.root.children:
            self.check_attributes(element, element.attrib)
            if element.tag == "compiler":
                angle = element.attrib.get("angle", "degree")
                if angle not in ("degree", "radian"):
                    raise self.error(element, f"angle='{angle}' must be degree or radian")
                self.angle_scale = 1.0 if angle == "radian" else math.pi / 180.0
                self.inertia_from_geom = element.attrib.get("inertiafromgeom", "auto")
            elif element.tag == "option":
                timestep = float(self.floats(element, element.attrib, "timestep", 1, [timestep])[0])
                gravity = self.floats(element, element.attrib, "gravity", 3, gravity)
                for child in element.children:
                    if child.tag != "flag":
                        raise self.error(child, "unsupported element inside <option>")
            elif element.tag == "worldbody":
                if worldbody is not None:
                    raise self.error(element, "a second <worldbody>")
                worldbody = element
            elif element.tag == "actuator":
                actuators.extend(element.children)
            elif element.tag == "custom":
                custom.extend(element.children)
            elif element.tag == "default" or element.tag in IGNORED:
                continue
            else:
                raise self.error(element, "element is not supported by warp-regail's MJCF subset")
        if worldbody is None:
            raise CharacterError(f"{self.path}: no <worldbody>")
        self.read_worldbody(worldbody)
        for element in actuators:
            self.read_actuator(element)
        name = self.root.attrib.get("model") or os.path.splitext(os.path.basename(self.path))[0]
        character = Character(name, self.path, self.links, self.joints, self.shapes, timestep=timestep, gravity=gravity)
        self.read_custom(custom, character)
        self.validate_masses(character)
        return character

    def read_worldbody(self, worldbody: Element):
        roots = []
        for element in worldbody.children:
            if element.tag == "body":
                roots.append(element)
            elif element.tag == "geom":
                kind = self.defaults.attributes(element).get("type", "sphere")
                if kind != "plane":
                    raise self.error(element, "only a ground plane may be a <geom> of <worldbody>; put shapes in a body")
            elif element.tag not in IGNORED:
                raise self.error(element, "element is not supported in <worldbody>")
        if len(roots) != 1:
            raise self.error(worldbody, f"<worldbody> must hold exactly one root body (the character tree), found {len(roots)}")
        self.read_body(roots[0], parent=-1)

    # -- bodies
    def read_body(self, element: Element, parent: int):
        attrs = self.defaults.attributes(element)
        self.check_attributes(element, attrs)
        name = attrs.get("name")
        if not name:
            raise self.error(element, "every body needs a name")
        if any(link.name == name for link in self.links):
            raise self.error(element, f"body name '{name}' is used twice (the bodies must form a tree with unique names)")
        index = len(self.links)
        link = Link(name, parent, self.floats(element, attrs, "pos", 3, [0, 0, 0]), self.orientation(element, attrs),
                    0.0, np.zeros(3), np.zeros((3, 3)), line=element.line)
        self.links.append(link)

        hinges, children, inertial, geoms = [], [], None, []
        for child in element.children:
            if child.tag == "freejoint" or (child.tag == "joint" and self.defaults.attributes(child).get("type") == "free"):
                if parent != -1:
                    raise self.error(child, "a free joint is only allowed on the root body")
                hinges.append(("free", child))
            elif child.tag == "joint":
                hinges.append(("hinge", child))
            elif child.tag == "body":
                children.append(child)
            elif child.tag == "inertial":
                inertial = child
            elif child.tag == "geom":
                geoms.append(child)
            elif child.tag not in IGNORED:
                raise self.error(child, "element is not supported inside <body>")

        free = [h for kind, h in hinges if kind == "free"]
        hinges = [h for kind, h in hinges if kind == "hinge"]
        if parent == -1:
            if len(free) != 1 or hinges:
                raise self.error(element, "the root body must have exactly one <freejoint/> and no hinges")
        elif hinges:  # a body without hinges is welded to its parent (e.g. the AMP humanoid's hands)
            self.read_joint(element, index, hinges)

        for geom in geoms:
            self.read_geom(geom, index)
        self.read_inertia(element, index, inertial, geoms)
        for child in children:
            self.read_body(child, index)

    def read_joint(self, body: Element, link: int, hinges: list):
        if len(hinges) not in (1, 3):
            raise self.error(body, f"has {len(hinges)} hinge joints; a joint has 1 or 3 DOFs (three hinges = Euler angles), or none (welded)")
        axes, lower, upper, armature, damping, names, anchors = [], [], [], [], [], [], []
        for hinge in hinges:
            attrs = self.defaults.attributes(hinge)
            self.check_attributes(hinge, attrs)
            kind = attrs.get("type", "hinge")
            if kind != "hinge":
                raise self.error(hinge, f"joint type '{kind}' is not supported (only hinge, and free on the root)")
            name = attrs.get("name")
            if not name:
                raise self.error(hinge, "every hinge needs a name (actuators and clips refer to it)")
            if name in self.hinges:
                raise self.error(hinge, f"joint name '{name}' is used twice")
            for key in ("frictionloss", "ref", "stiffness"):
                if float(attrs.get(key, 0.0)) != 0.0:
                    raise self.error(hinge, f"{key}={attrs[key]} is not supported (must be 0)")
            axis = self.floats(hinge, attrs, "axis", 3, [0, 0, 1])
            if np.linalg.norm(axis) < 1e-9:
                raise self.error(hinge, "axis has zero length")
            if attrs.get("limited", "auto") == "false" or "range" not in attrs:
                raise self.error(hinge, "needs a range: ReGAIL maps every action onto its joint's Euler limits")
            low, high = self.floats(hinge, attrs, "range", 2) * self.angle_scale
            if low > high:
                raise self.error(hinge, f"range min {attrs['range'].split()[0]} > max {attrs['range'].split()[1]}")
            value = float(attrs.get("armature", 0.0))
            if value < 0:
                raise self.error(hinge, f"armature={value} is negative")
            passive = float(attrs.get("damping", 0.0))
            if passive < 0:
                raise self.error(hinge, f"damping={passive} is negative")
            axes.append(axis / np.linalg.norm(axis))
            lower.append(low)
            upper.append(high)
            armature.append(value)
            damping.append(passive)
            names.append(name)
            anchors.append(self.floats(hinge, attrs, "pos", 3, [0, 0, 0]))
        if any(np.abs(a - anchors[0]).max() > 1e-9 for a in anchors):
            raise self.error(body, "the hinges of one joint must share one pos (a single rotation centre)")
        index = len(self.joints)
        n = len(hinges)
        joint = Joint(_joint_name(names, self.links[link].name), link, names, self.num_dofs, np.array(axes), anchors[0],
                      np.array(lower), np.array(upper), np.array(armature), np.array(damping),
                      np.zeros(n), np.zeros(n), np.zeros(n))
        for k, (name, hinge) in enumerate(zip(names, hinges)):
            self.hinges[name] = (index, k, hinge)
            attrs = self.defaults.attributes(hinge)
            if "actuatorfrcrange" in attrs:
                joint.torque_limit[k] = np.abs(self.floats(hinge, attrs, "actuatorfrcrange", 2)).max()
        self.joints.append(joint)
        self.links[link].joint = index
        self.num_dofs += n

    def read_geom(self, element: Element, link: int):
        attrs = self.defaults.attributes(element)
        self.check_attributes(element, attrs)
        kind = attrs.get("type", "sphere")
        if kind not in SHAPES:
            raise self.error(element, f"geom type '{kind}' is not supported (sphere, capsule, box)")
        name = attrs.get("name") or f"{self.links[link].name}_{kind}{sum(s.link == link for s in self.shapes)}"
        if kind == "capsule" and "fromto" in attrs:
            ends = self.floats(element, attrs, "fromto", 6)
            axis = ends[3:] - ends[:3]
            length = np.linalg.norm(axis)
            if length < 1e-9:
                raise self.error(element, "fromto has zero length")
            radius = self.floats(element, attrs, "size")[0:1]
            pos, quat, size = 0.5 * (ends[:3] + ends[3:]), quat_from_z_to(axis), np.array([radius[0], 0.5 * length])
        else:
            need = {"sphere": 1, "capsule": 2, "box": 3}[kind]
            size = self.floats(element, attrs, "size")
            if len(size) < need:
                raise self.error(element, f"{kind} size needs {need} numbers, got {len(size)}")
            size = size[:need]
            pos, quat = self.floats(element, attrs, "pos", 3, [0, 0, 0]), self.orientation(element, attrs)
        if np.any(size <= 0):
            raise self.error(element, f"size {attrs.get('size')} must be positive")
        self.shapes.append(Shape(name, kind, link, pos, quat, size))

    def read_inertia(self, body: Element, index: int, inertial: Element | None, geoms: list):
        link = self.links[index]
        use_geoms = self.inertia_from_geom == "true" or (self.inertia_from_geom == "auto" and inertial is None)
        if not use_geoms:
            if inertial is None:
                raise self.error(body, "has no <inertial> and inertiafromgeom is false")
            attrs = inertial.attrib
            self.check_attributes(inertial, attrs)
            mass = float(self.floats(inertial, attrs, "mass", 1)[0])
            if mass <= 0:
                raise self.error(inertial, f"mass={mass} must be positive")
            if "fullinertia" in attrs:
                xx, yy, zz, xy, xz, yz = self.floats(inertial, attrs, "fullinertia", 6)
                inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
            else:
                rotation = quat_to_matrix(self.orientation(inertial, attrs))
                inertia = rotation @ np.diag(self.floats(inertial, attrs, "diaginertia", 3)) @ rotation.T
            eigen = np.linalg.eigvalsh(inertia)
            if eigen.min() <= 0 or eigen[0] + eigen[1] < eigen[2] * (1 - 1e-6):
                raise self.error(inertial, "inertia must be positive definite and satisfy the triangle inequality")
            link.mass, link.com, link.inertia = mass, self.floats(inertial, attrs, "pos", 3, [0, 0, 0]), inertia
            return
        masses, centres, inertias = [], [], []
        for shape, element in zip([s for s in self.shapes if s.link == index], geoms):
            attrs = self.defaults.attributes(element)
            if "mass" in attrs:
                mass = float(attrs["mass"])
                if mass < 0:
                    raise self.error(element, f"mass={mass} is negative")
                mass, principal = shape_mass_from_given(shape.kind, shape.size, mass)
            else:
                density = float(attrs.get("density", 1000.0))
                if density < 0:
                    raise self.error(element, f"density={density} is negative")
                mass, principal = shape_mass_inertia(shape.kind, shape.size, density)
            rotation = quat_to_matrix(shape.quat)
            masses.append(mass)
            centres.append(shape.pos)
            inertias.append(rotation @ np.diag(principal) @ rotation.T)
        total = float(sum(masses))
        if total <= 0:
            raise self.error(body, "has no mass: give it an <inertial> or geoms with positive density")
        com = sum(m * c for m, c in zip(masses, centres)) / total
        inertia = np.zeros((3, 3))
        for m, c, i in zip(masses, centres, inertias):
            d = c - com
            inertia += i + m * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
        link.mass, link.com, link.inertia = total, com, inertia

    # -- actuators and custom fields
    def read_actuator(self, element: Element):
        if element.tag not in ("position", "motor"):
            raise self.error(element, "actuator type is not supported (position or motor)")
        attrs = self.defaults.attributes(element)
        self.check_attributes(element, attrs)
        target = attrs.get("joint")
        if target not in self.hinges:
            raise self.error(element, f"actuator on unknown joint '{target}'")
        index, k, _ = self.hinges[target]
        joint = self.joints[index]
        gear = float(self.floats(element, attrs, "gear", None, [1.0])[0])
        if element.tag == "position":
            if gear != 1.0:
                raise self.error(element, "gear must be 1 on a position actuator")
            kp, kv = float(attrs.get("kp", 1.0)), float(attrs.get("kv", 0.0))
            if kp < 0 or kv < 0:
                raise self.error(element, f"kp={kp} and kv={kv} must be non-negative")
            joint.stiffness_max[k], joint.damping_max[k] = kp, kv
        if "forcerange" in attrs and attrs.get("forcelimited", "auto") != "false":
            low, high = self.floats(element, attrs, "forcerange", 2)
            if low > high:
                raise self.error(element, f"forcerange min {low} > max {high}")
            joint.torque_limit[k] = max(abs(low), abs(high))
        elif element.tag == "motor" and "ctrlrange" in attrs:
            joint.torque_limit[k] = gear * np.abs(self.floats(element, attrs, "ctrlrange", 2)).max()

    def read_custom(self, elements: list, character: Character):
        names = {link.name: i for i, link in enumerate(self.links)}
        for element in elements:
            if element.tag not in ("text", "numeric"):
                raise self.error(element, "only <text> and <numeric> custom fields are supported")
            key, data = element.attrib.get("name", ""), element.attrib.get("data", "")
            if not key.startswith("regail_"):
                continue
            if key in ("regail_feet", "regail_hands", "regail_head", "regail_neck"):
                links = []
                for word in data.split():
                    if word not in names:
                        raise self.error(element, f"names unknown link '{word}'")
                    links.append(names[word])
                if key in ("regail_head", "regail_neck"):
                    if len(links) != 1:
                        raise self.error(element, "must name exactly one link")
                    setattr(character, key[7:], links[0])
                else:
                    setattr(character, key[7:], links)
            elif key in ("regail_head_top", "regail_gaze_axis"):
                setattr(character, key[7:], self.floats(element, element.attrib, "data", 3))
            else:
                raise self.error(element, f"unknown ReGAIL custom field '{key}'")
        if character.neck < 0 and character.head >= 0:  # gaze goals default to the head's parent frame
            character.neck = max(self.links[character.head].parent, 0)

    def validate_masses(self, character: Character):
        for link in self.links:
            if link.mass <= 0:
                raise CharacterError(f"{self.path}:{link.line}: <body name='{link.name}'>: mass must be positive")


def _joint_name(hinge_names: list, link_name: str) -> str:
    """'right_hip_x', 'right_hip_y', 'right_hip_z' -> 'right_hip'; a lone hinge keeps its name."""
    if len(hinge_names) == 1:
        return hinge_names[0]
    prefix = os.path.commonprefix(hinge_names).rstrip("_")
    return prefix or link_name
