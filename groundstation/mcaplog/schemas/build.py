"""Building blocks of the channel schemas (schemas.py, schemas_loop.py): JSON Schema
fragments for numbers, objects and 3-vectors."""

from __future__ import annotations

from typing import Any

JsonSchema = dict[str, Any]


def num(description: str) -> JsonSchema:
    return {"type": "number", "description": description}


def obj(
    properties: dict[str, JsonSchema],
    required: list[str] | None = None,
    *,
    additional: bool = False,
    title: str | None = None,
    description: str | None = None,
) -> JsonSchema:
    s: JsonSchema = {"type": "object", "properties": properties}
    s["required"] = list(properties) if required is None else required
    s["additionalProperties"] = additional
    if title is not None:
        s["title"] = title
    if description is not None:
        s["description"] = description
    return s


def vec3(description: str) -> JsonSchema:
    return obj({"x": num("x"), "y": num("y"), "z": num("z")}, description=description)
