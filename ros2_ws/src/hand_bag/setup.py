from setuptools import find_packages, setup

package_name = "hand_bag"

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
    description="Record every topic to MCAP (a rosbag2 bag) and play MCAP bags onto the topics.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "recorder_node=hand_bag.recorder_node:main",
            "player_node=hand_bag.player_node:main",
        ],
    },
)
