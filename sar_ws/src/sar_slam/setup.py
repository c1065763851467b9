from glob import glob

from setuptools import find_packages, setup

package_name = "sar_slam"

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
    maintainer="SAR stack maintainers",
    maintainer_email="maintainers@sar-stack.org",
    description="Per-robot Rao-Blackwellized particle-filter SLAM (dissertation ch. 3).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "slam_node = sar_slam.slam_node:main",
        ],
    },
)
