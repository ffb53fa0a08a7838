from setuptools import find_packages, setup

package_name = "fish_graph"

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
    maintainer="Fish robot maintainers",
    maintainer_email="maintainers@fish-robot.dev",
    description=(
        "The graph contract of the fish robot stack: topic names, QoS, joint names, frames"
        " and rotations, node entry point and parameter helpers."
    ),
    license="Apache-2.0",
    tests_require=["pytest"],
)
