"""ROS_DOMAIN_ID reservations, so parallel graphs on one machine never hear each other."""

from __future__ import annotations

import fcntl
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import IO

#: Fast DDS maps domain ids 0..232 to ports on Linux; 0 is everybody's default, so skip it.
DOMAIN_ID_RANGE = range(1, 101)


@dataclass
class DomainReservation:
    """A domain id held through an exclusive lock file until released."""

    domain_id: int
    _lock: IO[str] | None

    def release(self) -> None:
        """Give the id back (also done by the OS when the process ends)."""
        if self._lock is not None:
            self._lock.close()
            self._lock = None


def reserve_domain_id(lock_dir: Path | None = None) -> DomainReservation:
    """Take the first domain id in DOMAIN_ID_RANGE that no live process holds.

    The hold is an flock on ``<tmp>/dcsteer-domains/<id>.lock``; children
    that inherit the environment share the id, and a crashed holder frees
    it automatically because the kernel drops its locks.
    """
    folder = lock_dir or Path(tempfile.gettempdir()) / "dcsteer-domains"
    folder.mkdir(parents=True, exist_ok=True)
    start = os.getpid() % len(DOMAIN_ID_RANGE)
    ids = list(DOMAIN_ID_RANGE)
    for domain_id in ids[start:] + ids[:start]:
        handle = open(folder / f"{domain_id}.lock", "w")  # noqa: SIM115 (held open on purpose)
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        return DomainReservation(domain_id, handle)
    raise RuntimeError(
        f"every ROS_DOMAIN_ID in {DOMAIN_ID_RANGE.start}..{DOMAIN_ID_RANGE.stop - 1} is held by a running dcsteer graph"
    )
