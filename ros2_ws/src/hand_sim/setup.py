from setuptools import find_packages, setup

package_name = "hand_sim"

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
    description="MuJoCo simulation of the tendon-driven hand.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sim_node=hand_sim.sim_node:main",
            "demonstrator_node=hand_sim.demonstrator_node:main",
            "hand-demonstrator=hand_sim.demonstrator_cli:main",
        ],
    },
)
