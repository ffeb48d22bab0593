from glob import glob

from setuptools import find_packages, setup

package_name = "hand_description"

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
    description="The Pupin hand as data: parameters, generated MJCF and URDF, tendon geometry.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "hand-description=hand_description.cli:main",
        ],
    },
)
