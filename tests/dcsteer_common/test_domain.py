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
