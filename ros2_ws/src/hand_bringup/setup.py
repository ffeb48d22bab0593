from glob import glob

from setuptools import find_packages, setup

package_name = "hand_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", glob("launch/*.launch.yaml")),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Hand stack developers",
    maintainer_email="hand-stack@example.org",
    description="Launch files, configuration and the hand command.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "hand=hand_bringup.cli:main",
        ],
    },
)
