from glob import glob

from setuptools import find_packages, setup

package_name = "dcsteer_bench"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml") + glob("config/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="dcsteer developers",
    maintainer_email="dcsteer@example.com",
    description="The ROS-free closed loop, its benchmarks, ARC I's gain search and the sweeps on Dask.",
    license="Apache-2.0",
)
