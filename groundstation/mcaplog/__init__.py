"""MCAP logging shared by the ground station and the emulator: topics, schemas, writer, reader.

Reading back: `read_messages` (decoded messages), `summary` (channels and counts),
`read_metadata` / `metadata_records` (the metadata records: the run's `RUN_METADATA`, ...).

Schemas are JSON Schema ("jsonschema"), messages JSON; Foxglove's well-known schemas where one
fits (foxglove.PoseInFrame, foxglove.Log), `quadlink.<Name>` otherwise. Topics are defined once
in `topics.py`.
"""

from groundstation.mcaplog.errors import McapLogError, UnknownTopicError
from groundstation.mcaplog.payloads import (
    hl_command,
    hl_command_from_output,
    log_message,
    pose_in_frame,
    quaternion_from_euler,
    setpoint,
    timestamp,
    vehicle_state,
)
from groundstation.mcaplog.reader import (
    RUN_METADATA,
    ChannelSummary,
    LoggedMessage,
    LogSummary,
    MetadataRecord,
    metadata_records,
    read_messages,
    read_metadata,
    summary,
)
from groundstation.mcaplog.schemas.registry import SCHEMAS, LogLevel, validation_errors
from groundstation.mcaplog.topics import (
    EVENTS_TOPIC,
    GLOBAL_TOPICS,
    LOOP_TOPIC,
    OPERATOR_TOPIC,
    SCENARIO_RESULT_TOPIC,
    VEHICLE_STREAMS,
    VehicleTopics,
    schema_for_topic,
    vehicle_topic,
)
from groundstation.mcaplog.writer import LogWriter, encode_json

__all__ = [
    "EVENTS_TOPIC",
    "GLOBAL_TOPICS",
    "LOOP_TOPIC",
    "OPERATOR_TOPIC",
    "RUN_METADATA",
    "SCENARIO_RESULT_TOPIC",
    "SCHEMAS",
    "VEHICLE_STREAMS",
    "ChannelSummary",
    "LogLevel",
    "LogSummary",
    "LogWriter",
    "LoggedMessage",
    "McapLogError",
    "MetadataRecord",
    "UnknownTopicError",
    "VehicleTopics",
    "encode_json",
    "hl_command",
    "hl_command_from_output",
    "log_message",
    "metadata_records",
    "pose_in_frame",
    "quaternion_from_euler",
    "read_messages",
    "read_metadata",
    "schema_for_topic",
    "setpoint",
    "summary",
    "timestamp",
    "validation_errors",
    "vehicle_state",
    "vehicle_topic",
]
