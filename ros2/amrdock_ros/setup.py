"""ament_python package of the amrdock ROS 2 nodes (installs with colcon or pip)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "amrdock_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="amrdock",
    maintainer_email="dev@amrdock.invalid",
    description="ROS 2 nodes over the amrdock stack: the simulator as a ROS 2 robot, the stack as nodes",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sim_node = amrdock_ros.sim_node:main",
            "stack = amrdock_ros.stack_node:main",
        ],
    },
)
