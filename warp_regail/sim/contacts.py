"""Contact slot tables of a character and its projectile cubes: built once from the shapes, static on
the device. Slots are numbered ground, then pairs, then each cube's entries; `body_a` / `body_b` name
the bodies a slot joins (link index, num_links + cube, or -1 for the terrain)."""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product

import numpy as np
import warp as wp

from ..assets.character import Character, Shape
from ..assets.rotations import quat_to_matrix
from ..kernels import contacts as kernels

BOX_CORNERS = np.array(list(product((-1.0, 1.0), repeat=3)))
KIND = {"sphere": kernels.SHAPE_SPHERE, "capsule": kernels.SHAPE_CAPSULE, "box": kernels.SHAPE_BOX}


def shape_segments(shape: Shape):
    """(start, end, radius) in the link frame: a capsule's axis, a sphere's centre, a box's corners."""
    rotation = quat_to_matrix(shape.quat)
    if shape.kind == "sphere":
        return [(shape.pos, shape.pos, shape.size[0])]
    if shape.kind == "capsule":
        half = rotation @ np.array([0.0, 0.0, shape.size[1]])
        return [(shape.pos - half, shape.pos + half, shape.size[0])]
    return [(c, c, 0.0) for c in shape.pos + (BOX_CORNERS * shape.size) @ rotation.T]


def segments_and_points(shape: Shape):
    """shape_segments, plus each capsule's ends and middle as zero-length segments (spheres)."""
    points = [(point, point, radius) for point, radius in ground_points(shape)] if shape.kind == "capsule" else []
    return shape_segments(shape) + points


def ground_points(shape: Shape):
    """Points with radius that touch the ground first: sphere centre, capsule ends and middle, box corners."""
    points = []
    for start, end, radius in shape_segments(shape):
        points += [(start, radius)] if np.allclose(start, end) else [(start, radius), ((start + end) / 2, radius), (end, radius)]
    return points


def _shape_size(shape: Shape) -> np.ndarray:
    """The kernels' vec3: sphere (radius, 0, 0), capsule (radius, half length, 0), box half extents."""
    size = np.zeros(3)
    size[: len(shape.size)] = shape.size
    return size


@dataclass
class ContactSlots:
    num_projectiles: int
    body_a: wp.array
    body_b: wp.array
    ground_link: wp.array
    ground_point: wp.array
    ground_radius: wp.array
    pair_link_a: wp.array
    pair_link_b: wp.array
    segment_start: wp.array
    segment_end: wp.array
    segment_radius: wp.array
    shape_kind: wp.array
    shape_transform: wp.array
    shape_size: wp.array
    projectile_kind: wp.array
    projectile_link: wp.array
    projectile_corner: wp.array
    projectile_segment_start: wp.array
    projectile_segment_end: wp.array
    projectile_segment_radius: wp.array
    projectile_shape_kind: wp.array
    projectile_shape_transform: wp.array
    projectile_shape_size: wp.array

    @property
    def num_ground(self) -> int:
        return self.ground_link.shape[0]

    @property
    def num_pairs(self) -> int:
        return self.pair_link_a.shape[0]

    @property
    def projectile_entries(self) -> int:
        """Slots per cube."""
        return self.projectile_kind.shape[0]

    @property
    def num_slots(self) -> int:
        return self.num_ground + self.num_pairs + self.num_projectiles * self.projectile_entries

    @property
    def ranges(self) -> dict:
        """Slot index ranges by kind."""
        pairs_end = self.num_ground + self.num_pairs
        return {"ground": slice(0, self.num_ground), "self": slice(self.num_ground, pairs_end),
                "projectile": slice(pairs_end, self.num_slots)}

    @classmethod
    def from_character(cls, character: Character, device: str, self_collision: bool = True,
                       num_projectiles: int = 0) -> "ContactSlots":
        ground = [(s.link, p, r) for s in character.shapes for p, r in ground_points(s)]
        pairs = []
        if self_collision:
            for i, first in enumerate(character.shapes):
                for second in character.shapes[i + 1:]:
                    if character.adjacent(first.link, second.link):
                        continue
                    # Segment of one shape against the other shape; boxes are tested both ways by their corners.
                    if first.kind == "box" and second.kind == "box":
                        pairs += _pairs(first, second) + _pairs(second, first)
                    elif first.kind == "box":
                        pairs += _pairs(second, first)
                    else:
                        pairs += _pairs(first, second)
        # Per cube: its corners on the terrain, every link segment against it, its corners against every shape.
        # A segment's one deepest point misses what a spinning cube (tens of rad/s after a hit) brings in within
        # a step elsewhere along it: a corner or an edge sweeping into its middle, a face tilting into its other
        # end; hence the corner slots and each capsule's ends and middle as spheres.
        entries = [(kernels.PROJECTILE_CORNER_GROUND, 0, corner, *_NO_SEGMENT, *_NO_SHAPE) for corner in BOX_CORNERS]
        entries += [(kernels.PROJECTILE_SEGMENT_CUBE, shape.link, np.zeros(3), start, end, radius, *_NO_SHAPE)
                    for shape in character.shapes for start, end, radius in segments_and_points(shape)]
        entries += [(kernels.PROJECTILE_CORNER_SHAPE, shape.link, corner, *_NO_SEGMENT, *_shape_entry(shape))
                    for shape in character.shapes for corner in BOX_CORNERS]
        cube = lambda k: character.num_links + k
        body_a = [link for link, _, _ in ground] + [pair[0] for pair in pairs]
        body_b = [-1] * len(ground) + [pair[1] for pair in pairs]
        for k in range(num_projectiles):
            for kind, link, *_ in entries:
                if kind == kernels.PROJECTILE_SEGMENT_CUBE:
                    a, b = link, cube(k)
                elif kind == kernels.PROJECTILE_CORNER_GROUND:
                    a, b = cube(k), -1
                else:
                    a, b = cube(k), link
                body_a.append(a)
                body_b.append(b)

        def array(values, dtype, shape_of_empty):
            values = np.asarray(values, dtype=np.float32 if dtype is not int else np.int32)
            return wp.array(values.reshape(shape_of_empty) if values.size == 0 else values, dtype=dtype, device=device)

        column = lambda rows, k: [row[k] for row in rows]
        return cls(
            num_projectiles=num_projectiles,
            body_a=array(body_a, int, (0,)),
            body_b=array(body_b, int, (0,)),
            ground_link=array(column(ground, 0), int, (0,)),
            ground_point=array(column(ground, 1), wp.vec3, (0, 3)),
            ground_radius=array(column(ground, 2), float, (0,)),
            pair_link_a=array(column(pairs, 0), int, (0,)),
            pair_link_b=array(column(pairs, 1), int, (0,)),
            segment_start=array(column(pairs, 2), wp.vec3, (0, 3)),
            segment_end=array(column(pairs, 3), wp.vec3, (0, 3)),
            segment_radius=array(column(pairs, 4), float, (0,)),
            shape_kind=array(column(pairs, 5), int, (0,)),
            shape_transform=array(column(pairs, 6), wp.transform, (0, 7)),
            shape_size=array(column(pairs, 7), wp.vec3, (0, 3)),
            projectile_kind=array(column(entries, 0), int, (0,)),
            projectile_link=array(column(entries, 1), int, (0,)),
            projectile_corner=array(column(entries, 2), wp.vec3, (0, 3)),
            projectile_segment_start=array(column(entries, 3), wp.vec3, (0, 3)),
            projectile_segment_end=array(column(entries, 4), wp.vec3, (0, 3)),
            projectile_segment_radius=array(column(entries, 5), float, (0,)),
            projectile_shape_kind=array(column(entries, 6), int, (0,)),
            projectile_shape_transform=array(column(entries, 7), wp.transform, (0, 7)),
            projectile_shape_size=array(column(entries, 8), wp.vec3, (0, 3)),
        )


def _shape_entry(shape: Shape) -> tuple:
    """(kind, transform in the link frame with Warp's x, y, z, w quaternion, size) of a shape."""
    quat = shape.quat
    return KIND[shape.kind], np.concatenate([shape.pos, [quat[1], quat[2], quat[3], quat[0]]]), _shape_size(shape)


_NO_SEGMENT = (np.zeros(3), np.zeros(3), 0.0)
_NO_SHAPE = (0, np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]), np.zeros(3))


def _pairs(segments_of: Shape, against: Shape) -> list:
    return [(segments_of.link, against.link, start, end, radius, *_shape_entry(against))
            for start, end, radius in shape_segments(segments_of)]
