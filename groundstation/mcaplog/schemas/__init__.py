"""JSON schemas of every MCAP channel.

Foxglove's well-known schemas where one fits, ours (`quadlink.<Name>`) elsewhere."""

from groundstation.mcaplog.schemas.registry import (
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    SCHEMAS,
    LogLevel,
    schema_bytes,
    validation_errors,
)

__all__ = [
    "MESSAGE_ENCODING",
    "SCHEMAS",
    "SCHEMA_ENCODING",
    "LogLevel",
    "schema_bytes",
    "validation_errors",
]
