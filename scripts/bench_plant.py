#!/usr/bin/env python3
"""ROS-free benchmark of the simulated truck's core (see dcsteer_plant.bench)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "ros2_ws/src/dcsteer_common"), str(ROOT / "ros2_ws/src/dcsteer_plant")]

from dcsteer_plant.bench import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
