from setuptools import find_packages, setup

package_name = "hand_control"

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
    description="Computed-torque tendon controller and the design studies of the hand.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "controller_node=hand_control.controller_node:main",
            "hand-study=hand_control.study_cli:main",
        ],
    },
)
