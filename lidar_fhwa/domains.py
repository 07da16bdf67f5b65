"""A ROS 2 domain of its own for a graph that replays a recording.

A replay publishes on the graph's usual topics. On the domain of a live graph (a field
unit's, or another replay's on the same host) the two graphs hear each other: replayed
objects reach the live tracker, and each report holds the other's vehicles. Seen here: of
two station replays side by side on one domain, one tracker got the other's frames (out of
order, counted as drops) and one report the other's carriages. So a replay claims a domain
no other replay on this host holds (a lock file each, released when the process ends,
however it ends) and other than the one the environment names (where a live graph runs).
"""

from __future__ import annotations

import fcntl
import random
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

DOMAINS = range(1, 101)
"""The domains a replay may claim: ROS 2's portable range is 0-101, and 0 is the default
domain a live graph runs on."""


class DomainError(Exception):
    """No domain left to claim, or a domain asked for that is out of range."""


def check_domain(domain: int) -> int:
    """``domain`` if it is a ROS 2 domain id a replay may use (0-101).

    Raises:
        DomainError: If it is outside 0-101.

    """
    if not 0 <= domain <= 101:
        msg = f'a ROS 2 domain id is within 0..101 (portable on Linux), got {domain}'
        raise DomainError(msg)
    return domain


@contextmanager
def own_domain(avoid: str | None, folder: Path | None = None) -> Iterator[int]:
    """Claim a domain of :data:`DOMAINS` for as long as the context lasts.

    Args:
        avoid: The environment's ``ROS_DOMAIN_ID`` (a live graph's), never claimed.
        folder: Where the lock files lie (default: the temporary folder, which every
            process of this host shares).

    Raises:
        DomainError: If every domain is held.

    """
    where = folder or Path(tempfile.gettempdir())
    candidates = [d for d in DOMAINS if str(d) != (avoid or '').strip()]
    random.SystemRandom().shuffle(candidates)
    for domain in candidates:
        try:
            handle = (where / f'lidar_fhwa_domain_{domain}.lock').open('a')
        except OSError:  # another user's lock file: theirs, held or not
            continue
        with handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                continue
            yield domain
            return
    msg = (f'every ROS 2 domain {DOMAINS.start}-{DOMAINS.stop - 1} is held by another replay '
           f'on this host (lock files in {where}); pass --domain to choose one')
    raise DomainError(msg)
