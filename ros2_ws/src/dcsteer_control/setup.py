from glob import glob

from setuptools import find_packages, setup

package_name = "dcsteer_control"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/profiles", glob("profiles/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="dcsteer developers",
    maintainer_email="dcsteer@example.com",
    description="Handwheel feedback, ARC steering controller and swash-plate controller (Nhila 2018, ch. 5)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "handwheel_feedback = dcsteer_control.handwheel_feedback_node:main",
            "steering_controller = dcsteer_control.steering_controller_node:main",
            "swash_plate_controller = dcsteer_control.swash_plate_controller_node:main",
        ],
    },
)
