"""Reading a character: a bundled name or an MJCF file -> `Character` (the subset in character.py's
docstring), rejecting anything else with the file, line and element named."""

from __future__ import annotations

import os

import numpy as np

from .character import (CHARACTER_DIR, MASS_SHAPES, Character, Joint, Link, Shape, collision_shape, shape_mass_from_given,
                        shape_mass_inertia)
from .actuators import SERVO_DAMPING_RATIO_S, SERVO_SATURATION_RAD, ActuatorReader  # noqa: F401 (convert and tests import them here)
from .mjcf import DROPPABLE, IGNORED, UNSUPPORTED, CharacterError, Defaults, Element, parse_xml
from .rotations import matrix_to_quat, quat_from_z_to, quat_multiply, quat_to_matrix

DEFAULT_RANGE_DEG = 180.0  # a hinge without range: ±180°, a full turn (what MuJoCo allows unlimited), with a warning
GEOM_UNSUPPORTED = "replace it by capsules, boxes or spheres (a fromto capsule along the bone) and keep its mass with an <inertial>"


def character_path(name_or_path: str) -> str:
    """A bundled character name ('humanoid') or a path to an MJCF file."""
    if os.path.sep in name_or_path or name_or_path.endswith(".xml") or os.path.exists(name_or_path):
        return name_or_path
    path = os.path.join(CHARACTER_DIR, name_or_path + ".xml")
    if not os.path.exists(path):
        bundled = sorted(f[:-4] for f in os.listdir(CHARACTER_DIR) if f.endswith(".xml"))
        raise CharacterError(f"unknown character '{name_or_path}' (bundled: {', '.join(bundled)}; or give a .xml path)")
    return path


def load_character(name_or_path: str, drop_unsupported: bool = False) -> Character:
    """drop_unsupported (what `train.py convert` reads with): tendons, equality constraints, explicit
    contact pairs, actuators on tendons and joint frictionloss are left out and listed in
    `character.dropped` instead of being problems."""
    path = character_path(name_or_path)
    return MjcfReader(path, drop_unsupported).read()


class MjcfReader(ActuatorReader):
    """One MJCF file -> Character: bodies, joints, geoms, inertia, actuators (ActuatorReader), custom fields.
    Every problem of the file is collected and raised together as one CharacterError (`problems` lists them)."""

    def __init__(self, path: str, drop_unsupported: bool = False):
        super().__init__(path)
        self.drop_unsupported = drop_unsupported
        self.dropped: list[str] = []  # 'file:line: <element>: what was left out' (drop_unsupported only)
        self.root = parse_xml(path)
        self.defaults = Defaults(self.root, path)
        self.inertia_from_geom = "auto"
        self.links: list[Link] = []
        self.joints: list[Joint] = []
        self.shapes: list[Shape] = []
        self.geom_masses: dict[int, list] = {}  # link -> [(mass kind, size, pos, quat, element)]
        self.hinges: dict[str, tuple[int, int, Element]] = {}  # hinge name -> (joint, dof within joint, element)
        self.skipped: set[str] = set()  # names of bodies and joints that failed (already reported)
        self.servo_inferred: list[str] = []
        self.num_dofs = 0

    # -- top level
    def read(self) -> Character:
        worldbody = None
        actuators, custom, contact = [], [], []
        timestep, gravity = 1.0 / 240.0, np.array([0.0, 0.0, -9.81])
        for element in self.root.children:
            with self.collecting():
                self.check_attributes(element, element.attrib)
                if element.tag == "compiler":
                    self.set_compiler(element)
                    self.inertia_from_geom = element.attrib.get("inertiafromgeom", "auto")
                elif element.tag == "option":
                    for child in element.children:
                        if child.tag != "flag":
                            self.problems.append(f"{child.where(self.path)}: unsupported element inside <option>")
                    timestep = float(self.floats(element, element.attrib, "timestep", 1, [timestep])[0])
                    gravity = self.floats(element, element.attrib, "gravity", 3, gravity)
                elif element.tag == "worldbody":
                    if worldbody is not None:
                        raise self.error(element, "a second <worldbody>")
                    worldbody = element
                elif element.tag in ("actuator", "custom", "contact"):
                    {"actuator": actuators, "custom": custom, "contact": contact}[element.tag].extend(element.children)
                elif element.tag in DROPPABLE and self.drop_unsupported:
                    self.dropped.append(f"{element.where(self.path)}: left out ({DROPPABLE[element.tag]})")
                elif element.tag in UNSUPPORTED:
                    raise self.error(element, UNSUPPORTED[element.tag])
                elif element.tag != "default" and element.tag not in IGNORED:
                    raise self.error(element, "element is not supported by warp-regail's MJCF subset")
        if worldbody is None:
            self.problems.append(f"{self.path}: no <worldbody>")
        else:
            self.flatten_frames(worldbody, self.defaults)
            with self.collecting():
                self.read_worldbody(worldbody)
        for element in actuators:
            with self.collecting():
                self.read_actuator(element)
        self.infer_servos()
        if not self.links:
            self.raise_problems()
        name = self.root.attrib.get("model") or os.path.splitext(os.path.basename(self.path))[0]
        character = Character(name, self.path, self.links, self.joints, self.shapes, timestep=timestep, gravity=gravity)
        for element in contact:
            with self.collecting():
                self.read_contact(element, character)
        with self.collecting():
            self.read_custom(custom, character)
        self.validate_masses(character)
        self.raise_problems()
        character.warnings = self.warnings
        character.servo_inferred = self.servo_inferred
        character.dropped = self.dropped
        return character

    def read_worldbody(self, worldbody: Element):
        roots = []
        for element in worldbody.children:
            if element.tag == "body":
                roots.append(element)
            elif element.tag == "geom":
                kind = self.defaults.attributes(element).get("type", "sphere")
                if kind != "plane":
                    self.problems.append(f"{element.where(self.path)}: only a ground plane may be a <geom> of <worldbody>; "
                                         "put shapes in a body")
            elif element.tag not in IGNORED:
                self.problems.append(f"{element.where(self.path)}: element is not supported in <worldbody>")
        if len(roots) != 1:
            raise self.error(worldbody, f"<worldbody> must hold exactly one root body (the character tree), found {len(roots)}")
        self.read_body(roots[0], parent=-1)

    # -- bodies
    def read_body(self, element: Element, parent: int):
        attrs = self.defaults.attributes(element)
        self.check_attributes(element, attrs)
        name = attrs.get("name")
        try:
            if not name:
                raise self.error(element, "every body needs a name")
            if any(link.name == name for link in self.links):
                raise self.error(element, f"body name '{name}' is used twice (the bodies must form a tree with unique names)")
            link = Link(name, parent, self.floats(element, attrs, "pos", 3, [0, 0, 0]), self.orientation(element, attrs),
                        0.0, np.zeros(3), np.zeros((3, 3)), line=element.line)
        except CharacterError:
            self.skip_subtree(element)
            raise
        index = len(self.links)
        self.links.append(link)

        joints, children, inertial, geoms = [], [], None, []
        for child in element.children:
            if child.tag == "freejoint" or (child.tag == "joint" and self.defaults.attributes(child).get("type") == "free"):
                if parent != -1:
                    self.problems.append(f"{child.where(self.path)}: a free joint is only allowed on the root body")
                else:
                    joints.append(("free", child))
            elif child.tag == "joint":
                joints.append(("hinge", child))
            elif child.tag == "body":
                children.append(child)
            elif child.tag == "inertial":
                inertial = child
            elif child.tag == "geom":
                geoms.append(child)
            elif child.tag not in IGNORED:
                self.problems.append(f"{child.where(self.path)}: element is not supported inside <body>")

        free = [j for kind, j in joints if kind == "free"]
        hinges = [j for kind, j in joints if kind == "hinge"]
        if parent == -1:
            if len(free) != 1 or hinges:
                self.problems.append(f"{element.where(self.path)}: the root body must have exactly one <freejoint/> and no hinges")
        elif hinges:  # a body without hinges is welded to its parent (e.g. the AMP humanoid's hands)
            with self.collecting():
                try:
                    self.read_joint(element, index, hinges)
                except CharacterError:
                    self.skipped.update(self.defaults.attributes(h).get("name", "") for h in hinges)
                    raise
        self.geom_masses[index] = []
        for geom in geoms:
            with self.collecting():
                self.read_geom(geom, index)
        with self.collecting():
            self.read_inertia(element, index, inertial)
        for child in children:
            with self.collecting():
                self.read_body(child, index)

    def skip_subtree(self, element: Element):
        """Names below a body that failed: actuators and fields naming them are not reported again."""
        for child in [element] + element.children:
            if child.tag in ("body", "joint"):
                self.skipped.add(child.attrib.get("name", ""))
            if child.tag == "body" and child is not element:
                self.skip_subtree(child)

    def hinge_specs(self, hinges: list) -> list:
        """(element, attrs, name, axis, range or None) per DOF: a hinge is one, a ball three about x, y, z."""
        specs = []
        for hinge in hinges:
            attrs = self.defaults.attributes(hinge)
            self.check_attributes(hinge, attrs)
            kind, name = attrs.get("type", "hinge"), attrs.get("name")
            if kind == "slide":
                raise self.error(hinge, "slide joints are not supported (characters rotate at their joints): make it a "
                                        "hinge, or remove it to weld the body to its parent")
            if kind not in ("hinge", "ball"):
                raise self.error(hinge, f"joint type '{kind}' is not supported (hinge or ball, and free on the root)")
            if not name:
                raise self.error(hinge, "every joint needs a name (actuators and clips refer to it)")
            limited = attrs.get("limited", "auto") != "false" and "range" in attrs
            span = self.floats(hinge, attrs, "range", 2) * self.angle_scale if limited else None
            if kind == "hinge":
                axis = self.floats(hinge, attrs, "axis", 3, [0, 0, 1])
                if np.linalg.norm(axis) < 1e-9:
                    raise self.error(hinge, "axis has zero length")
                specs.append((hinge, attrs, name, axis / np.linalg.norm(axis), span))
                continue
            if float(attrs.get("stiffness", 0.0)) != 0.0:
                raise self.error(hinge, "stiffness on a ball joint (a spring on its quaternion) has no hinge equivalent: "
                                        "set it to 0, or write three hinges with their own stiffness")
            self.warn(hinge, f"ball joint read as three hinges {name}_x, {name}_y, {name}_z (intrinsic x-y-z Euler angles "
                             "in the body frame); `train.py convert` writes them so MuJoCo simulates the same system")
            for k, axis in enumerate("xyz"):
                specs.append((hinge, attrs, f"{name}_{axis}", np.eye(3)[k], None if span is None else np.array([-span[1], span[1]])))
        return specs

    def read_joint(self, body: Element, link: int, hinges: list):
        specs = self.hinge_specs(hinges)
        if len(specs) > 3:
            raise self.error(body, f"has {len(specs)} hinge DOFs; a joint has 1, 2 or 3 (Euler angles), or none (welded)")
        columns = {key: [] for key in ("axes", "lower", "upper", "armature", "damping", "stiffness", "spring_ref", "anchors")}
        names = []
        for hinge, attrs, name, axis, span in specs:
            if name in self.hinges or name in names:
                raise self.error(hinge, f"joint name '{name}' is used twice")
            if float(attrs.get("frictionloss", 0.0)) != 0.0:
                if not self.drop_unsupported:
                    raise self.error(hinge, f"frictionloss={attrs['frictionloss']} (dry joint friction) is not modelled: set "
                                            "it to 0 or remove it (joint damping is modelled), or `train.py convert` the file")
                self.dropped.append(f"{hinge.where(self.path)}: frictionloss={attrs['frictionloss']} left out (dry joint "
                                    "friction is not modelled)")
            if float(attrs.get("ref", 0.0)) != 0.0:
                raise self.error(hinge, f"ref={attrs['ref']} (a non-zero rest angle) is not supported: set it to 0 and turn "
                                        "the body's quat instead")
            if span is None:
                self.warn(hinge, f"{name}: no range, read as ±{DEFAULT_RANGE_DEG:g}° (ReGAIL maps actions onto joint "
                                 "limits: give the joint a range)")
                span = np.radians([-DEFAULT_RANGE_DEG, DEFAULT_RANGE_DEG])
            if span[0] > span[1]:
                raise self.error(hinge, f"range min {attrs['range'].split()[0]} > max {attrs['range'].split()[1]}")
            for key in ("armature", "damping", "stiffness"):
                value = float(attrs.get(key, 0.0))
                if value < 0:
                    raise self.error(hinge, f"{key}={value} is negative")
                columns[key].append(value)
            columns["axes"].append(axis)
            columns["lower"].append(span[0])
            columns["upper"].append(span[1])
            columns["spring_ref"].append(float(attrs.get("springref", 0.0)) * self.angle_scale)
            columns["anchors"].append(self.floats(hinge, attrs, "pos", 3, [0, 0, 0]))
            names.append(name)
        index, n = len(self.joints), len(specs)
        joint = Joint(_joint_name(names, self.links[link].name), link, names, self.num_dofs, np.array(columns["axes"]),
                      np.array(columns["anchors"]), np.array(columns["lower"]), np.array(columns["upper"]), np.array(columns["armature"]),
                      np.array(columns["damping"]), np.array(columns["stiffness"]), np.array(columns["spring_ref"]),
                      np.zeros(n), np.zeros(n), np.zeros(n))
        for k, (name, (hinge, attrs, *_)) in enumerate(zip(names, specs)):
            self.hinges[name] = (index, k, hinge)
            if "actuatorfrcrange" in attrs:
                joint.torque_limit[k] = np.abs(self.floats(hinge, attrs, "actuatorfrcrange", 2)).max()
        self.joints.append(joint)
        self.links[link].joint = index
        self.num_dofs += n

    def read_geom(self, element: Element, link: int):
        attrs = self.defaults.attributes(element)
        self.check_attributes(element, attrs)
        kind = attrs.get("type", "sphere")
        if kind in ("mesh", "hfield", "sdf"):
            raise self.error(element, f"geom type '{kind}' is not supported: {GEOM_UNSUPPORTED}")
        if kind not in MASS_SHAPES:
            raise self.error(element, f"geom type '{kind}' is not supported ({', '.join(MASS_SHAPES)})")
        name = attrs.get("name") or f"{self.links[link].name}_{kind}{len(self.geom_masses[link])}"
        if "fromto" in attrs:
            if kind not in ("capsule", "cylinder"):
                raise self.error(element, f"fromto on a {kind} is not supported: give it pos, an orientation and size")
            ends = self.floats(element, attrs, "fromto", 6)
            axis = ends[3:] - ends[:3]
            length = np.linalg.norm(axis)
            if length < 1e-9:
                raise self.error(element, "fromto has zero length")
            radius = self.floats(element, attrs, "size")[0:1]
            pos, quat, size = 0.5 * (ends[:3] + ends[3:]), quat_from_z_to(axis), np.array([radius[0], 0.5 * length])
        else:
            need = {"sphere": 1, "capsule": 2, "cylinder": 2, "box": 3, "ellipsoid": 3}[kind]
            size = self.floats(element, attrs, "size")
            if len(size) < need:
                raise self.error(element, f"{kind} size needs {need} numbers, got {len(size)}")
            size = size[:need]
            pos, quat = self.floats(element, attrs, "pos", 3, [0, 0, 0]), self.orientation(element, attrs)
        if np.any(size <= 0):
            raise self.error(element, f"size {attrs.get('size')} must be positive")
        self.geom_masses[link].append((kind, size, pos, quat, element))
        collides, collision_size, rotation = (kind, size, np.eye(3)) if kind in ("sphere", "capsule", "box") else collision_shape(kind, size)
        if collides != kind:
            self.warn(element, f"{kind} {' '.join(f'{v:g}' for v in size)} collides as the {collides} "
                               f"{' '.join(f'{v:.4g}' for v in collision_size)} (its mass and inertia are the {kind}'s)")
        self.shapes.append(Shape(name, collides, link, pos, quat_multiply(quat, matrix_to_quat(rotation)), collision_size))

    def read_inertia(self, body: Element, index: int, inertial: Element | None):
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
        for kind, size, pos, quat, element in self.geom_masses[index]:
            attrs = self.defaults.attributes(element)
            if "mass" in attrs:
                mass = float(attrs["mass"])
                if mass < 0:
                    raise self.error(element, f"mass={mass} is negative")
                mass, principal = shape_mass_from_given(kind, size, mass)
            else:
                density = float(attrs.get("density", 1000.0))
                if density < 0:
                    raise self.error(element, f"density={density} is negative")
                mass, principal = shape_mass_inertia(kind, size, density)
            rotation = quat_to_matrix(quat)
            masses.append(mass)
            centres.append(pos)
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

    # -- contact exclusions and custom fields (actuators: actuators.ActuatorReader)
    def read_contact(self, element: Element, character: Character):
        if element.tag == "pair":
            if self.drop_unsupported:
                self.dropped.append(f"{element.where(self.path)}: left out (self-collision covers every pair that is not "
                                    "adjacent or excluded)")
                return
            raise self.error(element, "explicit contact pairs are not supported: self-collision covers every pair that "
                                      "is not adjacent or excluded; remove the <pair>")
        if element.tag != "exclude":
            raise self.error(element, "only <exclude body1 body2> is supported inside <contact>")
        self.check_attributes(element, element.attrib)
        links = []
        for key in ("body1", "body2"):
            name = element.attrib.get(key)
            if name in self.skipped:
                return
            if name not in {link.name for link in self.links}:
                raise self.error(element, f"{key}='{name}' names no body")
            links.append(character.link_index(name))
        character.excluded.add(frozenset(links))

    def read_custom(self, elements: list, character: Character):
        names = {link.name: i for i, link in enumerate(self.links)}
        for element in elements:
            with self.collecting():
                self.read_field(element, character, names)
        if character.neck < 0 and character.head >= 0:  # gaze goals default to the head's parent frame
            character.neck = max(self.links[character.head].parent, 0)

    def read_field(self, element: Element, character: Character, names: dict):
        if element.tag not in ("text", "numeric"):
            raise self.error(element, "only <text> and <numeric> custom fields are supported")
        key, data = element.attrib.get("name", ""), element.attrib.get("data", "")
        if not key.startswith("regail_"):
            return
        if key in ("regail_feet", "regail_hands", "regail_head", "regail_neck"):
            links = []
            for word in data.split():
                if word in self.skipped:
                    continue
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

    def validate_masses(self, character: Character):
        for link in self.links:
            if link.mass <= 0:
                self.problems.append(f"{self.path}:{link.line}: <body name='{link.name}'>: mass must be positive")


def _joint_name(hinge_names: list, link_name: str) -> str:
    """'right_hip_x', 'right_hip_y', 'right_hip_z' -> 'right_hip'; a lone hinge keeps its name."""
    if len(hinge_names) == 1:
        return hinge_names[0]
    prefix = os.path.commonprefix(hinge_names).rstrip("_")
    return prefix or link_name
