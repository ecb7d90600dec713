from glob import glob

from setuptools import find_packages, setup

package_name = "rehab_hw_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/urdf", glob("urdf/*.urdf")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="Simulated rehabilitation robot + patient plant node",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "plant = rehab_hw_sim.plant_node:main",
            "robot_state_broadcaster = rehab_hw_sim.robot_state_broadcaster_node:main",
        ],
    },
)
