from glob import glob

from setuptools import find_packages, setup

package_name = "hand_servo_bridge"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Hand stack developers",
    maintainer_email="hand-stack@example.org",
    description="Bridge to the hand's Futaba command-type servo bus (CAN gateway or RS-485).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "bridge_node=hand_servo_bridge.bridge_node:main",
        ],
    },
)
