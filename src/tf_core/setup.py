from setuptools import find_packages, setup

package_name = "tf_core"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "scipy", "matplotlib", "pyyaml"],
    zip_safe=True,
    maintainer="Terrain-following project maintainers",
    maintainer_email="tf-maintainers@example.com",
    description="ROS-free core of the terrain-following controller (Lu and Pierson 1995)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "tf-reference = tf_core.cli.reference_cli:main",
            "tf-paper = tf_core.cli.paper_cli:main",
        ],
    },
)
