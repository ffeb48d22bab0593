from setuptools import find_packages, setup

package_name = "hand_runtime"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["fastdds_loopback.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Hand stack developers",
    maintainer_email="hand-stack@example.org",
    description="Node plumbing rclpy does not give: entry points, loopback DDS profile, command validation.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [

        ],
    },
)
