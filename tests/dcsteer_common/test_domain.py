"""Domain reservations never hand one id to two holders at once."""

from __future__ import annotations

from pathlib import Path

from dcsteer_common.domain import DOMAIN_ID_RANGE, reserve_domain_id


def test_reservations_are_exclusive_and_released(tmp_path: Path) -> None:
    held = [reserve_domain_id(tmp_path) for _ in range(5)]
    ids = [r.domain_id for r in held]
    assert len(set(ids)) == 5
    assert all(i in DOMAIN_ID_RANGE for i in ids)
    freed = held[0].domain_id
    for reservation in held:
        reservation.release()
    again = [reserve_domain_id(tmp_path) for _ in range(len(DOMAIN_ID_RANGE))]
    assert freed in {r.domain_id for r in again}


def test_a_chosen_id_is_held_and_a_second_graph_is_refused_by_name(tmp_path: Path) -> None:
    import subprocess
    import sys

    import pytest

    from dcsteer_common.domain import DomainInUseError, hold_domain_id

    # Another process (not an ancestor) holds 42, as a graph started in another terminal would.
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from pathlib import Path; "
         "from dcsteer_common.domain import hold_domain_id; held = hold_domain_id(42, Path(sys.argv[1])); "
         "print('held', flush=True); time.sleep(60)", str(tmp_path)],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        with pytest.raises(DomainInUseError, match=f"ROS_DOMAIN_ID=42 is used by a running dcsteer graph "
                                                   f"\\(process {holder.pid}\\)"):
            hold_domain_id(42, tmp_path)
        # The failed try kept the holder's name in the lock file; the free ids are still handed out.
        assert (tmp_path / "42.lock").read_text().strip() == str(holder.pid)
        assert hold_domain_id(43, tmp_path).domain_id == 43
    finally:
        holder.kill()
        holder.wait()
    # Freed when its holder ends.
    assert hold_domain_id(42, tmp_path).domain_id == 42


def test_an_id_an_ancestor_holds_is_shared_by_its_graphs(tmp_path: Path) -> None:
    """A test session holds its id and its graphs run on it: a child's hold is shared, not refused."""
    import subprocess
    import sys

    from dcsteer_common.domain import hold_domain_id

    held = hold_domain_id(7, tmp_path)
    child = subprocess.run(
        [sys.executable, "-c", "import sys; from pathlib import Path; from dcsteer_common.domain import "
         "hold_domain_id; print(hold_domain_id(7, Path(sys.argv[1])).domain_id)", str(tmp_path)],
        capture_output=True, text=True, check=True)
    assert child.stdout.strip() == "7"
    held.release()
