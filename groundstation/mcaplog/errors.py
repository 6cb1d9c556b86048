"""Errors of `groundstation.mcaplog`: one root, `McapLogError`."""

from __future__ import annotations


class McapLogError(Exception):
    """Root error of `groundstation.mcaplog`."""


class UnknownTopicError(McapLogError, KeyError):
    """The topic is not defined in groundstation/mcaplog/topics.py."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0])


class NotMcapError(McapLogError):
    """The file is not an MCAP log at all: it does not start with the MCAP magic."""
