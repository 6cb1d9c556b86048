"""Are two MCAP logs the same run? Compares every message's topic, times and bytes.

    python tests/tools/log_values.py A.mcap B.mcap

Metadata and schema texts are not compared (they name modules and hold wall-clock times);
the recorded values are: each message's topic, log and publish time and data, in order.
Exit status 0 when identical, 1 with the first difference otherwise.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

from mcap.reader import make_reader


def messages(path: Path) -> Iterator[tuple[str, int, int, bytes]]:
    with path.open("rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            yield channel.topic, message.log_time, message.publish_time, message.data


def compare(a: Path, b: Path) -> tuple[int, str | None]:
    """(messages compared, first difference or None)."""
    n = 0
    ia, ib = messages(a), messages(b)
    while True:
        ma, mb = next(ia, None), next(ib, None)
        if ma is None and mb is None:
            return n, None
        if ma != mb:
            return n, f"message {n}: {ma and ma[:3]} != {mb and mb[:3]}"
        n += 1


def main(argv: list[str]) -> int:
    a, b = Path(argv[0]), Path(argv[1])
    n, diff = compare(a, b)
    if diff:
        print(f"{a} vs {b}: differ at {diff}")
        return 1
    print(f"{a} vs {b}: {n} messages, identical topics, times and bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
