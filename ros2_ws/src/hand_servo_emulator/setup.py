from setuptools import find_packages, setup

package_name = "hand_servo_emulator"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Hand stack developers",
    maintainer_email="hand-stack@example.org",
    description="Emulator of the hand's servo bus hardware (forearm gateway, 23 Futaba "
                "servos) with the MuJoCo hand behind it.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "emulator_node=hand_servo_emulator.emulator_node:main",
        ],
    },
)
