from setuptools import find_packages, setup

package_name = "rehab_hw_canopen"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["eds/*.eds", "config/*.yaml"]},
    include_package_data=True,
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    description="CANopen (CiA 402) hardware component and emulated drives",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "emulated_drives = rehab_hw_canopen.emulator.process:main",
        ],
    },
)
