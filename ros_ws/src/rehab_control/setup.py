from setuptools import find_packages, setup

package_name = "rehab_control"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="Control laws, interpolators and PSTIL evaluator (cores + rclpy nodes)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "controller = rehab_control.controller_node:main",
            "interpolator = rehab_control.interpolator_node:main",
            "pstil_evaluator = rehab_control.pstil_evaluator_node:main",
        ],
    },
)
