"""Foxglove's 3D-scene schemas: `foxglove.FrameTransform` and `foxglove.SceneUpdate`.

Field names, nesting and required fields are those of Foxglove's published JSON Schemas
(foxglove-sdk `schemas/jsonschema/FrameTransform.json`, `SceneUpdate.json`; the `@foxglove/schemas`
npm package ships the same), written out here with the builders of `build.py`. The primitives
quadlink draws (cubes, cylinders, spheres, lines, texts) are spelled out field by field; the ones
it never writes (arrows, triangles, models) are arrays that stay empty.

FrameTransform is parent → child: it gives the child frame's origin (``translation``) and
orientation (``rotation``) in the parent frame, so a point p in the child frame is
``R(rotation) p + translation`` in the parent (Foxglove's examples: translation (1, 0, 0) puts the
child's origin at the parent's (1, 0, 0); with (1, 2, 0) and 90° about z the parent's (-1, 3, 0)
is the child's (1, 2, 0); tests/groundstation/mcaplog/test_foxglove_scene.py checks it). A
vehicle's pose in `world` (position, body → world rotation) is therefore the transform
`world` → `<vehicle>/truth`.
"""

from __future__ import annotations

from groundstation.mcaplog.schemas.build import JsonSchema, num, obj

TIME = obj(
    {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
    },
    title="time",
)
DURATION = obj(
    {"sec": {"type": "integer"}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
    title="duration",
)
VECTOR3 = obj({"x": num("x"), "y": num("y"), "z": num("z")}, title="foxglove.Vector3")
QUATERNION = obj(
    {"x": num("x"), "y": num("y"), "z": num("z"), "w": num("w")}, title="foxglove.Quaternion"
)
POSE = obj({"position": VECTOR3, "orientation": QUATERNION}, title="foxglove.Pose")
COLOR = obj(
    {"r": num("red 0-1"), "g": num("green 0-1"), "b": num("blue 0-1"), "a": num("alpha 0-1")},
    title="foxglove.Color",
)

FRAME_TRANSFORM = obj(
    {
        "timestamp": TIME,
        "parent_frame_id": {"type": "string", "description": "Name of the parent frame"},
        "child_frame_id": {"type": "string", "description": "Name of the child frame"},
        "translation": VECTOR3,
        "rotation": QUATERNION,
    },
    title="foxglove.FrameTransform",
    description="The child frame's origin and orientation in the parent frame (parent → child)",
)

_CUBE = obj({"pose": POSE, "size": VECTOR3, "color": COLOR}, title="foxglove.CubePrimitive")
_SPHERE = obj({"pose": POSE, "size": VECTOR3, "color": COLOR}, title="foxglove.SpherePrimitive")
_CYLINDER = obj(
    {
        "pose": POSE,
        "size": VECTOR3,
        "bottom_scale": num("0-1, bottom face diameter / bounding box"),
        "top_scale": num("0-1, top face diameter / bounding box"),
        "color": COLOR,
    },
    title="foxglove.CylinderPrimitive",
)
_TEXT = obj(
    {
        "pose": POSE,
        "billboard": {"type": "boolean"},
        "font_size": num("font size (pixels if scale_invariant)"),
        "scale_invariant": {"type": "boolean"},
        "color": COLOR,
        "text": {"type": "string"},
    },
    title="foxglove.TextPrimitive",
)
_LINE = obj(
    {
        "type": {"type": "integer", "enum": [0, 1, 2],
                 "description": "0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"},
        "pose": POSE,
        "thickness": num("line width (pixels if scale_invariant, else metres)"),
        "scale_invariant": {"type": "boolean"},
        "points": {"type": "array", "items": obj({"x": num("x"), "y": num("y"), "z": num("z")},
                                                 title="foxglove.Point3")},
        "color": COLOR,
        "colors": {"type": "array", "items": COLOR, "description": "per point (or empty)"},
        "indices": {"type": "array", "items": {"type": "integer", "minimum": 0},
                    "description": "into points (or empty: all in order)"},
    },
    title="foxglove.LinePrimitive",
)  # fmt: skip
_UNUSED: JsonSchema = {"type": "array", "items": {"type": "object"}, "maxItems": 0}


def _array(items: JsonSchema) -> JsonSchema:
    return {"type": "array", "items": items}


SCENE_ENTITY = obj(
    {
        "timestamp": TIME,
        "frame_id": {"type": "string", "description": "Frame of reference"},
        "id": {"type": "string", "description": "replaces the entity of the same id on the topic"},
        "lifetime": DURATION,
        "frame_locked": {"type": "boolean", "description": "follow frame_id as it moves"},
        "metadata": _array(obj({"key": {"type": "string"}, "value": {"type": "string"}},
                               title="foxglove.KeyValuePair")),
        "arrows": _UNUSED,
        "cubes": _array(_CUBE),
        "spheres": _array(_SPHERE),
        "cylinders": _array(_CYLINDER),
        "lines": _array(_LINE),
        "triangles": _UNUSED,
        "texts": _array(_TEXT),
        "models": _UNUSED,
    },
    title="foxglove.SceneEntity",
)  # fmt: skip

SCENE_ENTITY_DELETION = obj(
    {
        "timestamp": TIME,
        "type": {"type": "integer", "enum": [0, 1], "description": "0 MATCHING_ID, 1 ALL"},
        "id": {"type": "string"},
    },
    title="foxglove.SceneEntityDeletion",
)

SCENE_UPDATE = obj(
    {"deletions": _array(SCENE_ENTITY_DELETION), "entities": _array(SCENE_ENTITY)},
    title="foxglove.SceneUpdate",
    description="An update to the entities displayed in a 3D scene",
)
