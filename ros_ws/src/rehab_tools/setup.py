from glob import glob

from setuptools import find_packages, setup

package_name = "rehab_tools"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/nodesets", glob("nodesets/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="The rehab CLI, node sets, runners, benchmarks",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "rehab = rehab_tools.cli:main",
            "loop_echo = rehab_tools.bench.loop_echo:main",
        ],
    },
)
