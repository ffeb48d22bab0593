from glob import glob

from setuptools import find_packages, setup

package_name = "hand_description"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    # presets and the committed generated MJCF/URDF travel with the module
    package_data={package_name: ["presets/*.yaml", "generated/*/*.xml", "generated/*/*.urdf"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        *[("share/" + package_name + "/" + d, glob(package_name + "/" + d + "/*"))
          for d in ("generated/pupin", "generated/dexterous17", "generated/human22")],
    ],
    install_requires=["setuptools"],
    zip_safe=False,  # presets and generated files are read from the package folder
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
