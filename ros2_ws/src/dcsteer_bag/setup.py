from glob import glob

from setuptools import find_packages, setup

package_name = "dcsteer_bag"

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
    description="Recording and replay of the dcsteer graph: recorder, players, CAN log replay, report.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "topic_relay = dcsteer_bag.topic_relay:main",
            "recorder = dcsteer_bag.recorder:main",
            "player = dcsteer_bag.player:main",
            "lockstep_player = dcsteer_bag.lockstep_player:main",
        ],
    },
)
