"""A command line's stdout into a pipe whose reader has gone (`... | head -1`): a quiet end.

Both programs (`groundstation`, `firmware-emu`) run their `main` through `run_piped`: output
that meets a closed pipe ends the program with status 141, as a program killed by SIGPIPE
(128 + 13), and no traceback; 1 already means a failed scenario, replay or script step. Any
other BrokenPipeError (a dead subprocess's pipe) is a real error and propagates.
"""

from __future__ import annotations

import os
import select
import sys
from collections.abc import Callable, Sequence

SIGPIPE_STATUS = 141  # 128 + SIGPIPE, what `| head` gives a program killed by the signal


def stdout_reader_gone() -> bool:
    """Whether stdout is a pipe (or socket) whose reader has closed it."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        return False  # not a file descriptor (captured): the broken pipe is elsewhere
    if not hasattr(select, "poll"):
        return True  # no poll (Windows): as the Python docs' recipe, assume it is stdout
    poller = select.poll()
    poller.register(fd, select.POLLOUT)
    return any(ev & (select.POLLERR | select.POLLHUP) for _, ev in poller.poll(0))


def run_piped(program: Callable[[Sequence[str] | None], int], argv: Sequence[str] | None) -> int:
    """`program(argv)`, with stdout flushed inside (so a write to a closed pipe fails here)."""
    try:
        try:
            status = program(argv)
        except SystemExit:  # argparse's --help and usage errors
            sys.stdout.flush()
            raise
        sys.stdout.flush()
        return status
    except BrokenPipeError:
        if not stdout_reader_gone():
            raise
        # The Python docs' recipe (signal, "Note on SIGPIPE"): stdout to devnull, so that the
        # interpreter's flush of what is still buffered does not fail again at exit.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return SIGPIPE_STATUS
