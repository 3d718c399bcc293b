"""Packaging for tf_bag (ament_python)."""

from setuptools import find_packages, setup

PACKAGE = "tf_bag"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools", "mcap", "numpy", "pyyaml", "rosbags", "zstandard"],
    extras_require={"test": ["pytest"]},
    zip_safe=True,
    maintainer="terrain-following maintainers",
    maintainer_email="tf@example.invalid",
    description="rosbag2-compatible MCAP recording, reading, replay and inspection.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "tf-bag = tf_bag.cli:main",
        ],
    },
)
