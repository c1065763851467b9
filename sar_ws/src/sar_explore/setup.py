from glob import glob

from setuptools import find_packages, setup

package_name = "sar_explore"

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
    description=("Frontier explorer with the percolator, planner and path follower "
                 "(dissertation 4.1)."),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "explore_node = sar_explore.explore_node:main",
        ],
    },
)
