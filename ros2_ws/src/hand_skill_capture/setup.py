from glob import glob

from setuptools import find_packages, setup

package_name = "hand_skill_capture"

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
    description="RGB-D marker capture of a human hand, skeleton fit and retargeting.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "hand-capture=hand_skill_capture.cli:main",
            "capture_node=hand_skill_capture.capture_node:main",
            "grasp_player_node=hand_skill_capture.grasp_player_node:main",
        ],
    },
)
