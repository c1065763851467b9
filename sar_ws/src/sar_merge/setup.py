from glob import glob

from setuptools import find_packages, setup

package_name = "sar_merge"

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
    description="Ground-station map merging: SIFT and connected-component keypoints with RANSAC (dissertation 4.2).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "merge_node = sar_merge.merge_node:main",
            "merge_cli = sar_merge.merge_cli:_entry",
            "merge_bench = sar_merge.bench:_entry",
        ],
    },
)
