from glob import glob

from setuptools import find_packages, setup

package_name = "fish_control"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Fish robot maintainers",
    maintainer_email="maintainers@fish-robot.dev",
    description=(
        "Gaits, gait synthesis and cycle-averaged heading and depth control"
        " (paper sections 5 and 6)."
    ),
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "gait_generator = fish_control.entry_points:gait_generator",
            "heading_controller = fish_control.entry_points:heading_controller",
            "depth_controller = fish_control.entry_points:depth_controller",
        ],
    },
)
