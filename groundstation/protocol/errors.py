"""The protocol package's one exception type."""

from __future__ import annotations


class ProtocolError(Exception):
    """A message cannot be encoded, or one frame handed to a strict decoder is not valid.

    Streaming decoders never raise this: they count the problem and resynchronise.
    """
