"""Collision detection with fixed contact slots, so every array keeps its size and the step stays
graph-capturable.

Every slot joins a body a to a body b: a character link (index < num_links), a projectile cube
(num_links + k) or, for b only, the terrain (-1). Ground slots are points with a radius on a link
(sphere centre; capsule ends and middle; box corners) tested against the terrain (a heightfield, or a
plane of any normal). Pair slots test a segment with a radius on link a (a capsule's axis, a sphere's
centre, a box corner) against a shape on link b (sphere, capsule or box). Projectile slots test a cube's
corners against the terrain and against every link shape, and every link segment against the cube.
Each slot writes a world point on a, a point on b, the normal from b to a and the signed distance
(negative = penetration) into one row of per-env slot arrays; the constraint stage turns slots closer
than the margin into rows.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward simulation only: no adjoint code to compile

from .terrain import terrain_height_normal
from .threads import per_element

SHAPE_SPHERE = 0
SHAPE_CAPSULE = 1
SHAPE_BOX = 2

PROJECTILE_CORNER_GROUND = 0  # a cube corner against the terrain
PROJECTILE_SEGMENT_CUBE = 1  # a link segment against the cube
PROJECTILE_CORNER_SHAPE = 2  # a cube corner against a link shape

FAR = 1.0e9  # distance of a slot that cannot touch (an inactive cube's)


@wp.func
def terrain_contact(centre: wp.vec3, radius: float, use_heightfield: int, plane_normal: wp.vec3, plane_offset: float,
                    heights: wp.array2d(dtype=float), cell: float, terrain_offset: wp.vec2):
    """Contact point on the sphere, terrain normal and signed distance of a sphere against the terrain."""
    normal = plane_normal
    gap = wp.dot(centre, normal) - plane_offset
    if use_heightfield != 0:
        height, field_normal = terrain_height_normal(heights, cell, terrain_offset, centre)
        normal = field_normal
        gap = (centre[2] - height) * normal[2]  # exact distance to the plane of the triangle below
    return centre - normal * radius, normal, gap - radius


@per_element
def ground_contacts(
    env: int,
    slot: int,
    link_transform: wp.array2d(dtype=wp.transform),
    slot_link: wp.array(dtype=int),
    slot_point: wp.array(dtype=wp.vec3),
    slot_radius: wp.array(dtype=float),
    use_heightfield: int,
    plane_normal: wp.vec3,
    plane_offset: float,
    heights: wp.array2d(dtype=float),
    cell: float,
    terrain_offset: wp.array(dtype=wp.vec2),
    # outputs (num_envs, num_slots); ground slots come first
    contact_point_a: wp.array2d(dtype=wp.vec3),
    contact_point_b: wp.array2d(dtype=wp.vec3),
    contact_normal: wp.array2d(dtype=wp.vec3),
    contact_distance: wp.array2d(dtype=float),
):
    centre = wp.transform_point(link_transform[env, slot_link[slot]], slot_point[slot])
    point, normal, distance = terrain_contact(centre, slot_radius[slot], use_heightfield, plane_normal, plane_offset, heights,
                                              cell, terrain_offset[env])
    contact_point_a[env, slot] = point
    contact_point_b[env, slot] = point
    contact_normal[env, slot] = normal
    contact_distance[env, slot] = distance


@wp.func
def closest_on_segment(p0: wp.vec3, p1: wp.vec3, point: wp.vec3):
    d = p1 - p0
    length_sq = wp.dot(d, d)
    t = float(0.0)
    if length_sq > 1.0e-12:
        t = wp.clamp(wp.dot(point - p0, d) / length_sq, 0.0, 1.0)
    return p0 + d * t


@wp.func
def closest_segment_segment(p0: wp.vec3, p1: wp.vec3, q0: wp.vec3, q1: wp.vec3):
    """Closest points between segments p0-p1 and q0-q1 (Ericson, Real-Time Collision Detection 5.1.9)."""
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = wp.dot(d1, d1)
    e = wp.dot(d2, d2)
    f = wp.dot(d2, r)
    s = float(0.0)
    t = float(0.0)
    if a <= 1.0e-12 and e <= 1.0e-12:
        return wp.spatial_vector(p0, q0)
    if a <= 1.0e-12:
        t = wp.clamp(f / e, 0.0, 1.0)
    else:
        c = wp.dot(d1, r)
        if e <= 1.0e-12:
            s = wp.clamp(-c / a, 0.0, 1.0)
        else:
            b = wp.dot(d1, d2)
            denom = a * e - b * b
            if denom > 1.0e-12:
                s = wp.clamp((b * f - c * e) / denom, 0.0, 1.0)
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = wp.clamp(-c / a, 0.0, 1.0)
            elif t > 1.0:
                t = 1.0
                s = wp.clamp((b - c) / a, 0.0, 1.0)
    return wp.spatial_vector(p0 + d1 * s, q0 + d2 * t)


@wp.func
def closest_on_box(half: wp.vec3, point: wp.vec3):
    """Closest point of a box's surface (box frame) to `point`; a point inside maps onto the nearest face."""
    clamped = wp.vec3(wp.clamp(point[0], -half[0], half[0]), wp.clamp(point[1], -half[1], half[1]),
                      wp.clamp(point[2], -half[2], half[2]))
    if wp.length_sq(clamped - point) > 0.0:
        return clamped
    axis = int(0)
    depth = half[0] - wp.abs(point[0])
    for i in range(1, 3):
        if half[i] - wp.abs(point[i]) < depth:
            depth = half[i] - wp.abs(point[i])
            axis = i
    face = point
    face[axis] = wp.where(point[axis] >= 0.0, half[axis], -half[axis])
    return face


@wp.func
def box_signed_distance(half: wp.vec3, point: wp.vec3):
    outside = wp.vec3(wp.max(wp.abs(point[0]) - half[0], 0.0), wp.max(wp.abs(point[1]) - half[1], 0.0),
                      wp.max(wp.abs(point[2]) - half[2], 0.0))
    inside = wp.max(wp.max(wp.abs(point[0]) - half[0], wp.abs(point[1]) - half[1]), wp.abs(point[2]) - half[2])
    return wp.length(outside) + wp.min(inside, 0.0)


@wp.func
def deepest_on_segment(half: wp.vec3, p0: wp.vec3, p1: wp.vec3):
    """The segment point of least signed distance to the box: a convex function, so golden-section search."""
    low = float(0.0)
    high = float(1.0)
    ratio = 0.6180339887
    for _ in range(28):
        t0 = high - (high - low) * ratio
        t1 = low + (high - low) * ratio
        if box_signed_distance(half, p0 + (p1 - p0) * t0) < box_signed_distance(half, p0 + (p1 - p0) * t1):
            high = t1
        else:
            low = t0
    return p0 + (p1 - p0) * (0.5 * (low + high))


@wp.func
def segment_shape_contact(p0: wp.vec3, p1: wp.vec3, radius_a: float, frame_b: wp.transform, kind: int, size: wp.vec3):
    """Points on a (segment p0-p1 with a radius) and on shape b, normal from b to a, signed distance."""
    radius_b = float(0.0)
    inside = bool(False)
    a = wp.vec3(0.0)
    b = wp.vec3(0.0)
    if kind == SHAPE_BOX:
        inverse = wp.transform_inverse(frame_b)
        on_segment = deepest_on_segment(size, wp.transform_point(inverse, p0), wp.transform_point(inverse, p1))
        inside = box_signed_distance(size, on_segment) < 0.0
        a = wp.transform_point(frame_b, on_segment)
        b = wp.transform_point(frame_b, closest_on_box(size, on_segment))
    else:
        half = wp.vec3(0.0, 0.0, size[1])  # a sphere is a capsule of zero length
        radius_b = size[0]
        closest = closest_segment_segment(p0, p1, wp.transform_point(frame_b, -half), wp.transform_point(frame_b, half))
        a = wp.spatial_top(closest)
        b = wp.spatial_bottom(closest)
    offset = a - b
    gap = wp.length(offset)
    normal = wp.vec3(0.0, 0.0, 1.0)
    if gap > 1.0e-9:
        normal = offset / gap
    if inside:  # the segment point is inside the box: push it out through the nearest face
        normal = -normal
        gap = -gap
    return a - normal * radius_a, b + normal * radius_b, normal, gap - radius_a - radius_b


@per_element
def pair_contacts(
    env: int,
    pair: int,
    link_transform: wp.array2d(dtype=wp.transform),
    pair_link_a: wp.array(dtype=int),
    pair_link_b: wp.array(dtype=int),
    segment_start: wp.array(dtype=wp.vec3),
    segment_end: wp.array(dtype=wp.vec3),
    segment_radius: wp.array(dtype=float),
    shape_kind: wp.array(dtype=int),
    shape_transform: wp.array(dtype=wp.transform),
    shape_size: wp.array(dtype=wp.vec3),
    first_slot: int,
    cutoff: float,
    # outputs (num_envs, num_slots), pair p in slot first_slot + p
    contact_point_a: wp.array2d(dtype=wp.vec3),
    contact_point_b: wp.array2d(dtype=wp.vec3),
    contact_normal: wp.array2d(dtype=wp.vec3),
    contact_distance: wp.array2d(dtype=float),
):
    """A self pair's closest points and signed distance. Pairs whose bounding spheres are more than `cutoff`
    apart (most pairs, most of the time) get that gap instead, a lower bound of their distance, with the
    spheres' centres as points: the contact rows only look at slots nearer than their reach."""
    frame_a = link_transform[env, pair_link_a[pair]]
    frame_b = wp.transform_multiply(link_transform[env, pair_link_b[pair]], shape_transform[pair])
    p0 = wp.transform_point(frame_a, segment_start[pair])
    p1 = wp.transform_point(frame_a, segment_end[pair])
    kind = shape_kind[pair]
    size = shape_size[pair]
    centre_a = 0.5 * (p0 + p1)
    centre_b = wp.transform_get_translation(frame_b)
    bound_b = wp.where(kind == SHAPE_BOX, wp.length(size), size[0] + size[1])  # half extents; radius + half length
    offset = centre_a - centre_b
    separation = wp.length(offset)
    gap = separation - 0.5 * wp.length(p1 - p0) - segment_radius[pair] - bound_b
    slot = first_slot + pair
    if gap > cutoff:
        contact_point_a[env, slot] = centre_a
        contact_point_b[env, slot] = centre_b
        contact_normal[env, slot] = offset / separation
        contact_distance[env, slot] = gap
        return
    point_a, point_b, normal, distance = segment_shape_contact(p0, p1, segment_radius[pair], frame_b, kind, size)
    contact_point_a[env, slot] = point_a
    contact_point_b[env, slot] = point_b
    contact_normal[env, slot] = normal
    contact_distance[env, slot] = distance


@per_element
def projectile_contacts(
    env: int,
    element: int,
    link_transform: wp.array2d(dtype=wp.transform),
    projectile_transform: wp.array2d(dtype=wp.transform),
    projectile_size: wp.array2d(dtype=float),
    projectile_active: wp.array2d(dtype=int),
    slot_kind: wp.array(dtype=int),
    slot_link: wp.array(dtype=int),
    corner: wp.array(dtype=wp.vec3),
    segment_start: wp.array(dtype=wp.vec3),
    segment_end: wp.array(dtype=wp.vec3),
    segment_radius: wp.array(dtype=float),
    shape_kind: wp.array(dtype=int),
    shape_transform: wp.array(dtype=wp.transform),
    shape_size: wp.array(dtype=wp.vec3),
    use_heightfield: int,
    plane_normal: wp.vec3,
    plane_offset: float,
    heights: wp.array2d(dtype=float),
    cell: float,
    terrain_offset: wp.array(dtype=wp.vec2),
    first_slot: int,
    # outputs (num_envs, num_slots), entry e of cube k in slot first_slot + k * entries + e
    contact_point_a: wp.array2d(dtype=wp.vec3),
    contact_point_b: wp.array2d(dtype=wp.vec3),
    contact_normal: wp.array2d(dtype=wp.vec3),
    contact_distance: wp.array2d(dtype=float),
):
    """The slot table's entry e for cube k; `corner` holds ±1 per axis, scaled by the cube's half size."""
    entries = slot_kind.shape[0]
    cube, entry = element // entries, element % entries
    slot = first_slot + cube * entries + entry
    frame = projectile_transform[env, cube]
    half = 0.5 * projectile_size[env, cube]
    kind = slot_kind[entry]
    point_a = wp.vec3(0.0)
    point_b = wp.vec3(0.0)
    normal = wp.vec3(0.0, 0.0, 1.0)
    distance = float(FAR)
    if projectile_active[env, cube] != 0:
        corner_point = wp.transform_point(frame, corner[entry] * half)
        if kind == PROJECTILE_CORNER_GROUND:
            point_a, normal, distance = terrain_contact(corner_point, 0.0, use_heightfield, plane_normal, plane_offset, heights,
                                                        cell, terrain_offset[env])
            point_b = point_a
        elif kind == PROJECTILE_SEGMENT_CUBE:
            link_frame = link_transform[env, slot_link[entry]]
            point_a, point_b, normal, distance = segment_shape_contact(
                wp.transform_point(link_frame, segment_start[entry]), wp.transform_point(link_frame, segment_end[entry]),
                segment_radius[entry], frame, SHAPE_BOX, wp.vec3(half, half, half))
        else:
            shape_frame = wp.transform_multiply(link_transform[env, slot_link[entry]], shape_transform[entry])
            point_a, point_b, normal, distance = segment_shape_contact(corner_point, corner_point, 0.0, shape_frame,
                                                                       shape_kind[entry], shape_size[entry])
    contact_point_a[env, slot] = point_a
    contact_point_b[env, slot] = point_b
    contact_normal[env, slot] = normal
    contact_distance[env, slot] = distance


@per_element
def track_deepest(
    env: int,
    slot: int,
    slot_distance: wp.array2d(dtype=float),
    # in/out: per slot, the least distance since the tracker was last cleared
    slot_deepest: wp.array2d(dtype=float),
):
    distance = slot_distance[env, slot]
    if not (distance >= slot_deepest[env, slot]):  # a NaN distance is kept too (wp.min would drop it)
        slot_deepest[env, slot] = distance
