"""Tag-to-object matching, done by the trusted side itself (DESIGN §3 "Exceptions and the human", H2; seed 001 §3.4).

A tag reading (RTLS id, position, dispersion) may only lend its exception to an object it certainly belongs to. The
match radius grows with every source of doubt (the tag's own dispersion, the camera's error at that distance, and how
far the object could have moved since the reading), and a match must be one tag to one object: anything ambiguous
gives no match, so no exception. Ambiguity can only make a decision stricter.

Standard library only; no clock, no randomness, no I/O. Deterministic: results never depend on input order, on
set iteration or on string hashing.
"""
from __future__ import annotations

from typing import Sequence

from models.checks import finite as _finite, non_negative as _non_negative
from models.geometry import Shape, point_distance


def match_radius(dispersion_m: float, camera_error_m: float, max_speed_mps: float, age_s: float) -> float:
    """Radius within which an object may be the tagged one (H2): tag dispersion + camera error at that distance +
    max speed x age of the reading (the object may have moved that far since)."""
    return (_non_negative(dispersion_m, "tag dispersion (m)") + _non_negative(camera_error_m, "camera error (m)")
            + _non_negative(max_speed_mps, "max speed (m/s)") * _non_negative(age_s, "reading age (s)"))


def camera_error_m(base_m: float, per_m: float, distance_m: float) -> float:
    """Camera position error at a distance: base + per_m x distance (depth error grows with range) (H2)."""
    return (_non_negative(base_m, "camera base error (m)")
            + _non_negative(per_m, "camera error per metre") * _non_negative(distance_m, "camera distance (m)"))


def _check_id(value: object, what: str) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{what} must be a non-empty string")
    return value


def match_tags(tags: Sequence[tuple[str, float, float, float]],
               objects: Sequence[tuple[str, Shape]]) -> dict[str, str]:
    """One-to-one tag -> object matches (H2; seed 001 §3.4, DESIGN §3 exceptions).

    ``tags``: (tag id, x, y, match radius); ``objects``: (object id, shape). A tag is a candidate for an object iff
    the tag's point is within its radius of the object's shape. A tag with two or more candidate objects, or an
    object with two or more candidate tags, gives no match for any of them. An id that occurs twice in its list is
    ambiguous too: it gets no match, yet still counts as a candidate wherever one of its entries is near.

    Returns {tag id: object id}, keys in sorted order; the result does not depend on the order of either list.
    """
    readings = []
    for i, entry in enumerate(tags):
        try:
            tag_id, x, y, radius = entry
        except (TypeError, ValueError):
            raise ValueError(f"tag entry {i} must be (tag id, x, y, radius)") from None
        readings.append((_check_id(tag_id, f"tag entry {i} id"), _finite(x, f"tag {tag_id!r} x"),
                         _finite(y, f"tag {tag_id!r} y"), _non_negative(radius, f"tag {tag_id!r} match radius")))
    bodies = []
    for i, entry in enumerate(objects):
        try:
            obj_id, shape = entry
        except (TypeError, ValueError):
            raise ValueError(f"object entry {i} must be (object id, shape)") from None
        if not isinstance(shape, Shape):
            raise ValueError(f"object {obj_id!r} shape must be a Shape")
        bodies.append((_check_id(obj_id, f"object entry {i} id"), shape))

    # Candidate relation by id, as dicts of sorted lists (no set iteration anywhere).
    tag_candidates: dict[str, list[str]] = {}
    obj_candidates: dict[str, list[str]] = {}
    for tag_id, x, y, radius in readings:
        tag_candidates.setdefault(tag_id, [])
        for obj_id, shape in bodies:
            if point_distance(shape, x, y) <= radius:
                _add_unique(tag_candidates[tag_id], obj_id)
                _add_unique(obj_candidates.setdefault(obj_id, []), tag_id)

    duplicated_tags = _duplicates(r[0] for r in readings)
    duplicated_objs = _duplicates(b[0] for b in bodies)
    matches: dict[str, str] = {}
    for tag_id in sorted(tag_candidates):
        cands = tag_candidates[tag_id]
        if len(cands) != 1 or tag_id in duplicated_tags:
            continue
        obj_id = cands[0]
        if len(obj_candidates[obj_id]) != 1 or obj_id in duplicated_objs:
            continue
        matches[tag_id] = obj_id
    return matches


def _add_unique(items: list[str], item: str) -> None:
    if item not in items:
        items.append(item)
        items.sort()


def _duplicates(ids) -> frozenset[str]:
    """Ids seen more than once (membership tests only; never iterated)."""
    seen: dict[str, int] = {}
    for i in ids:
        seen[i] = seen.get(i, 0) + 1
    return frozenset(i for i, n in seen.items() if n > 1)
