from setuptools import find_packages, setup

package_name = "rehab_studies"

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
    description="Research on the stack: the papers' reproductions, claim maps and their distributed batches",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
        ],
    },
)
