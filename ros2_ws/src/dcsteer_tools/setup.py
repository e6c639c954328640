from glob import glob

from setuptools import find_packages, setup

package_name = "dcsteer_tools"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml") + glob("config/*.json")),
        ("share/" + package_name + "/profiles", glob("profiles/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="dcsteer developers",
    maintainer_email="dcsteer@example.com",
    description="Tooling of the dcsteer graph: process launcher, MCAP recorder and player, report.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "container = dcsteer_tools.container:main",
            "topic_relay = dcsteer_tools.topic_relay:main",
            "recorder = dcsteer_tools.recorder:main",
            "player = dcsteer_tools.player:main",
            "lockstep_player = dcsteer_tools.lockstep_player:main",
        ],
    },
)
