from glob import glob

from setuptools import find_packages, setup

package_name = "sar_bringup"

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
    description="Orchestration (the sar command), parameter files, MCAP recorder and replayer, mission monitor and report.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sar = sar_bringup.cli:main",
            "monitor_node = sar_bringup.nodes.monitor_node:main",
        ],
    },
)
