"""ROS_DOMAIN_ID reservations, so parallel graphs on one machine never hear each other."""

from __future__ import annotations

import fcntl
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from dcsteer_common.dds import remove_broken_shm_ports

#: Fast DDS maps domain ids 0..232 to ports on Linux; 0 is everybody's default, so skip it.
DOMAIN_ID_RANGE = range(1, 101)


@dataclass
class DomainReservation:
    """A domain id held through an exclusive lock file until released."""

    domain_id: int
    _lock: IO[str] | None
    #: The domain's broken Fast DDS port segments removed when it was taken (dds.remove_broken_shm_ports).
    removed_segments: list[Path] = field(default_factory=list)

    def release(self) -> None:
        """Give the id back (also done by the OS when the process ends)."""
        if self._lock is not None:
            self._lock.close()
            self._lock = None


class DomainInUseError(RuntimeError):
    """The domain id asked for is held by another running dcsteer graph."""


def _lock_dir(lock_dir: Path | None) -> Path:
    folder = lock_dir or Path(tempfile.gettempdir()) / "dcsteer-domains"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _try_hold(path: Path) -> IO[str] | None:
    """The lock file at ``path``, locked and naming this process; None if another holds it (its pid kept)."""
    handle = open(path, "a+")  # noqa: SIM115 (held open on purpose); not "w": a failed try must keep the holder's pid
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        return None
    handle.seek(0)
    handle.truncate()
    handle.write(f"{os.getpid()}\n")
    handle.flush()
    return handle


def _taken(domain_id: int, handle: IO[str]) -> DomainReservation:
    """A domain just taken; its broken shared-memory port segments go first, or a node would hang on one."""
    return DomainReservation(domain_id, handle, remove_broken_shm_ports(domain_id))


def _lineage() -> set[int]:
    """This process, its parent, its parent's parent, and so on."""
    pids: set[int] = {os.getpid()}
    pid = os.getppid()
    while pid > 1 and pid not in pids:
        pids.add(pid)
        try:
            pid = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            break
    return pids


def hold_domain_id(domain_id: int, lock_dir: Path | None = None) -> DomainReservation:
    """Hold a domain id that was chosen (ROS_DOMAIN_ID), so that a second graph never joins it unknowingly.

    Two graphs on one domain hear each other's topics: each lockstep plant
    takes the other's commands, and both runs are wrong without an error. An
    id this process or an ancestor holds (a test session that chose it for
    its graphs) is shared, not held again. Raises DomainInUseError naming the holder otherwise.
    """
    path = _lock_dir(lock_dir) / f"{domain_id}.lock"
    handle = _try_hold(path)
    if handle is not None:
        return _taken(domain_id, handle)
    holder = path.read_text().strip()
    if holder.isdigit() and int(holder) in _lineage():
        return DomainReservation(domain_id, None)
    raise DomainInUseError(
        f"ROS_DOMAIN_ID={domain_id} is used by a running dcsteer graph (process {holder or 'unknown'}): two graphs "
        "on one domain hear each other's topics and break lockstep; unset ROS_DOMAIN_ID to take a free id, "
        "or choose another"
    )


def reserve_domain_id(lock_dir: Path | None = None) -> DomainReservation:
    """Take the first domain id in DOMAIN_ID_RANGE that no live process holds.

    The hold is an flock on ``<tmp>/dcsteer-domains/<id>.lock``; children
    that inherit the environment share the id, and a crashed holder frees
    it automatically because the kernel drops its locks.
    """
    folder = _lock_dir(lock_dir)
    start = os.getpid() % len(DOMAIN_ID_RANGE)
    ids = list(DOMAIN_ID_RANGE)
    for domain_id in ids[start:] + ids[:start]:
        handle = _try_hold(folder / f"{domain_id}.lock")
        if handle is not None:
            return _taken(domain_id, handle)
    raise RuntimeError(
        f"every ROS_DOMAIN_ID in {DOMAIN_ID_RANGE.start}..{DOMAIN_ID_RANGE.stop - 1} is held by a running dcsteer graph"
    )
