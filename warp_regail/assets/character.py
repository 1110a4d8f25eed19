"""Characters: an MJCF subset -> links, Euler joints, limits, servo maxima, shapes and masses.

The subset (README, "Bring your own character"): one free root body; per body one joint made
of one, two or three `hinge`s (intrinsic Euler angles in file order, each about its own pivot) or a
`ball` (read as three hinges x, y, z); passive joint damping and springs (stiffness
towards springref); capsule, sphere and box geoms, and cylinders and ellipsoids (their exact MuJoCo
mass and inertia; they collide as the capsule, sphere or box of `collision_shape`); `<inertial>` or
mass from geoms and density (MuJoCo's rules); `<default>` classes, `<include>`, `<frame>`;
`<contact><exclude>` pairs; `<position>`, `<velocity>`, `<motor>` and `<general>` actuators for maximal
stiffness, damping and torque limit (reader.py states the rule); `<custom>` text/numeric fields naming
the ReGAIL links. Anything else is rejected with the file, line and element named. The same file loads
in MuJoCo, which the tests use as the oracle.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np


_PACKAGE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHARACTER_DIR = os.path.join(_PACKAGE, "characters")
if not os.path.isdir(CHARACTER_DIR):  # source checkout or editable install: characters/ sits next to warp_regail/
    CHARACTER_DIR = os.path.join(os.path.dirname(_PACKAGE), "characters")

SHAPES = ("sphere", "capsule", "box")  # what collides
MASS_SHAPES = SHAPES + ("cylinder", "ellipsoid")  # what a geom may be


@dataclass
class Shape:
    """A collision shape in its link's frame. sphere: (radius,); capsule: (radius, half_length) along
    local z; box: half extents."""

    name: str
    kind: str
    link: int
    pos: np.ndarray
    quat: np.ndarray  # w, x, y, z
    size: np.ndarray


@dataclass
class Link:
    name: str
    parent: int  # -1 for the root
    pos: np.ndarray  # body origin in the parent frame at q = 0 (m)
    quat: np.ndarray  # body orientation in the parent frame at q = 0 (w, x, y, z)
    mass: float  # kg
    com: np.ndarray  # centre of mass in the link frame (m)
    inertia: np.ndarray  # 3x3 about the centre of mass, link frame (kg·m²)
    joint: int = -1  # index into Character.joints, -1 for the root and welded links
    line: int = 0


@dataclass
class Joint:
    """One 1- to 3-DOF joint: R = R(axis0, q0)·R(axis1, q1)·R(axis2, q2), intrinsic, hinge k turning
    about its pivot anchors[k] (carried, like its axis, by the hinges before it)."""

    name: str
    link: int
    dof_names: list
    dof_start: int  # first index in the joint-angle vector (qpos index 7 + dof_start)
    axes: np.ndarray  # (n, 3) unit axes in the link frame
    anchors: np.ndarray  # (n, 3) pivot of each hinge in the link frame at rest (m)
    lower: np.ndarray  # (n,) Euler limits (rad)
    upper: np.ndarray
    armature: np.ndarray  # (n,) kg·m²
    damping: np.ndarray  # (n,) passive damping N·m·s/rad
    spring_stiffness: np.ndarray  # (n,) passive spring N·m/rad: τ = −k (q − spring_ref)
    spring_ref: np.ndarray  # (n,) rad
    stiffness_max: np.ndarray  # (n,) maximal servo stiffness N·m/rad
    damping_max: np.ndarray  # (n,) maximal servo damping N·m·s/rad
    torque_limit: np.ndarray  # (n,) N·m

    @property
    def num_dofs(self) -> int:
        return len(self.dof_names)


@dataclass
class Character:
    name: str
    path: str
    links: list
    joints: list
    shapes: list
    feet: list = field(default_factory=list)  # link indices
    hands: list = field(default_factory=list)
    head: int = -1
    neck: int = -1  # the link whose frame gaze goals are expressed in
    head_top: np.ndarray = field(default_factory=lambda: np.zeros(3))  # in the head frame (m)
    gaze_axis: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))  # in the head frame
    timestep: float = 1.0 / 240.0
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    excluded: set = field(default_factory=set)  # frozensets {link a, link b} of <contact><exclude> pairs
    warnings: list = field(default_factory=list)  # 'file:line: <element>: what was assumed' strings
    servo_inferred: list = field(default_factory=list)  # DOF names without a position servo in the file
    dropped: list = field(default_factory=list)  # 'file:line: <element>: left out (why)' (read with drop_unsupported)

    @property
    def num_links(self) -> int:
        return len(self.links)

    @property
    def num_dofs(self) -> int:
        """Joint DOFs (Euler angles), without the free root."""
        return sum(joint.num_dofs for joint in self.joints)

    @property
    def nq(self) -> int:
        return 7 + self.num_dofs

    @property
    def nv(self) -> int:
        return 6 + self.num_dofs

    @property
    def total_mass(self) -> float:
        return float(sum(link.mass for link in self.links))

    def link_index(self, name: str) -> int:
        for i, link in enumerate(self.links):
            if link.name == name:
                return i
        raise KeyError(f"character '{self.name}' has no link '{name}'")

    def joint_index(self, name: str) -> int:
        for i, joint in enumerate(self.joints):
            if joint.name == name:
                return i
        raise KeyError(f"character '{self.name}' has no joint '{name}'")

    def dof_array(self, attribute: str) -> np.ndarray:
        """Concatenate a per-DOF joint attribute (e.g. 'lower', 'stiffness_max') over all joints."""
        return np.concatenate([getattr(joint, attribute) for joint in self.joints])

    def weld_link(self, link: int) -> int:
        """The link itself if it has a joint (or is the root), else the nearest such ancestor: what it is welded to."""
        while link > 0 and self.links[link].joint < 0:
            link = self.links[link].parent
        return link

    def adjacent(self, a: int, b: int) -> bool:
        """MuJoCo's self-collision filter: links welded together, parent and child with only joint-less
        links between them (filterparent), and <contact><exclude> pairs never collide."""
        weld_a, weld_b = self.weld_link(a), self.weld_link(b)
        if weld_a == weld_b or frozenset((a, b)) in self.excluded:
            return True
        parent_a = self.weld_link(self.links[weld_a].parent) if weld_a > 0 else -1
        parent_b = self.weld_link(self.links[weld_b].parent) if weld_b > 0 else -1
        return weld_a == parent_b or weld_b == parent_a

    def rest_q(self) -> np.ndarray:
        """Generalised coordinates of the rest pose: root at its file position, all angles 0."""
        q = np.zeros(self.nq)
        q[0:3] = self.links[0].pos
        q[3:7] = self.links[0].quat
        return q


# ---------------------------------------------------------------------------------------------
# Mass and inertia of shapes (MuJoCo's formulas).


def shape_mass_inertia(kind: str, size: np.ndarray, density: float):
    """Volume-based mass and principal inertia about the shape centre (MuJoCo's formulas)."""
    if kind == "cylinder":
        r, half_length = size
        mass = density * math.pi * r * r * 2.0 * half_length
        transverse = mass * (3.0 * r * r + 4.0 * half_length**2) / 12.0
        return mass, np.array([transverse, transverse, 0.5 * mass * r * r])
    if kind == "ellipsoid":
        a, b, c = size
        mass = density * 4.0 / 3.0 * math.pi * a * b * c
        return mass, mass / 5.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    if kind == "sphere":
        r = size[0]
        mass = density * 4.0 / 3.0 * math.pi * r**3
        return mass, np.full(3, 0.4 * mass * r * r)
    if kind == "box":
        a, b, c = size
        mass = density * 8.0 * a * b * c
        return mass, mass / 3.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    r, half_length = size
    height = 2.0 * half_length
    mass = density * (4.0 / 3.0 * math.pi * r**3 + math.pi * r * r * height)
    return mass, capsule_inertia(mass, r, height)


def capsule_inertia(mass, r, height):
    sphere_mass = mass * 4.0 * r / (4.0 * r + 3.0 * height)
    cylinder_mass = mass - sphere_mass
    transverse = cylinder_mass * (3 * r * r + height * height) / 12.0
    transverse += 0.4 * sphere_mass * r * r + sphere_mass * height * (3 * r + 2 * height) / 8.0
    axial = cylinder_mass * r * r / 2.0 + 0.4 * sphere_mass * r * r
    return np.array([transverse, transverse, axial])


def shape_mass_from_given(kind, size, mass):
    """Principal inertia of a shape whose mass is given (geom `mass`), uniform density."""
    unit_mass, unit_inertia = shape_mass_inertia(kind, size, 1.0)
    return mass, unit_inertia * (mass / unit_mass)


def collision_shape(kind: str, size: np.ndarray):
    """The collision stand-in of a cylinder or an ellipsoid, (kind, size, rotation of its frame in the geom's):
    a cylinder (r, h) is the capsule of its radius and length (half-length h − r) when h ≥ r, else the box
    (r, r, h) around it; an ellipsoid is the capsule along its longest semi-axis L with the larger other
    semi-axis r as radius (half-length L − r), or the sphere of radius L when all three are equal."""
    if kind == "cylinder":
        r, h = size
        if h >= r:
            return "capsule", np.array([r, h - r]), np.eye(3)
        return "box", np.array([r, r, h]), np.eye(3)
    longest = int(np.argmax(size))
    others = [k for k in range(3) if k != longest]
    radius = float(max(size[k] for k in others))
    if size[longest] - radius < 1e-9:
        return "sphere", np.array([radius]), np.eye(3)
    # columns: the capsule's x, y, z in the geom frame, z along the longest semi-axis (right-handed)
    z = np.eye(3)[longest]
    x = np.eye(3)[others[0]]
    return "capsule", np.array([radius, size[longest] - radius]), np.stack([x, np.cross(z, x), z], axis=1)
