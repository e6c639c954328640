import os
import sys
import tempfile
from glob import glob

from setuptools import find_packages, setup

package_name = "dcsteer_plant"

# The plant core's hot modules, compiled to C by mypyc from the same typed Python: 5-6x the speed,
# the same results (tests/dcsteer_plant/test_reference_runs.py). DCSTEER_PURE_PYTHON=1 builds without it
# (to profile or debug the Python; scripts/lib/bootstrap.sh rebuilds when it changes).
COMPILED_MODULES = [
    f"{package_name}/{module}.py"
    for module in (
        "cylinder", "driver", "faults", "load", "pump", "sensors", "swash_plate", "tire", "truck", "truck_parameters",
        "vehicle",
    )
]


# The setup.py commands that build; colcon also runs this file only to read the package's metadata.
BUILD_COMMANDS = {"build", "build_ext", "build_py", "install", "develop", "bdist_wheel", "bdist_egg"}


def compiled(generated_c_dir: str) -> list:
    """The extension modules mypyc makes of COMPILED_MODULES, its C sources and cache in ``generated_c_dir``."""
    if os.environ.get("DCSTEER_PURE_PYTHON") == "1" or not BUILD_COMMANDS & set(sys.argv[1:]):
        return []
    try:
        from mypyc.build import mypycify
    except ImportError as exc:
        raise SystemExit(
            f"dcsteer_plant: mypyc (part of mypy) is needed to compile the plant core and is missing ({exc}); "
            "install mypy, or build with DCSTEER_PURE_PYTHON=1 to leave the core interpreted"
        ) from exc

    options = ["--ignore-missing-imports", f"--cache-dir={generated_c_dir}/mypy-cache"]
    return mypycify([*options, *COMPILED_MODULES], opt_level="3", target_dir=generated_c_dir)


# The generated C lives only while setup() builds it, outside the source tree.
with tempfile.TemporaryDirectory(prefix=f"{package_name}-mypyc-") as generated_c:
    setup(
        name=package_name,
        version="0.1.0",
        packages=find_packages(exclude=["test"]),
        data_files=[
            ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
            ("share/" + package_name, ["package.xml"]),
            ("share/" + package_name + "/config", glob("config/*.yaml") + glob("config/*.dbc")),
            ("share/" + package_name + "/profiles", glob("profiles/*.yaml")),
        ],
        install_requires=["setuptools"],
        ext_modules=compiled(generated_c),
        zip_safe=False,
        maintainer="dcsteer developers",
        maintainer_email="dcsteer@example.com",
        description="The simulated DC steer-by-wire truck (Nhila 2018, chapter 4) and the CAN bridge",
        license="Apache-2.0",
        entry_points={
            "console_scripts": [
                "truck_sim = dcsteer_plant.truck_sim_node:main",
                "truck_can_sim = dcsteer_plant.truck_can_sim_node:main",
                "can_bridge = dcsteer_plant.can_bridge_node:main",
            ],
        },
    )
