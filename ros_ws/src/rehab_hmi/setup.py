from glob import glob

from setuptools import find_packages, setup

package_name = "rehab_hmi"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/nodesets", glob("nodesets/*.yaml")),
        ("share/" + package_name + "/rules", glob("rules/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="Recorder, player, node-set runner, bag analysis and reports, CLI",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "recorder = rehab_hmi.recorder_node:main",
            "player = rehab_hmi.player_node:main",
            "hmi = rehab_hmi.hmi_node:main",
            "loop_echo = rehab_hmi.bench.loop_echo:main",
            "rehab = rehab_hmi.cli:main",
        ],
    },
)
