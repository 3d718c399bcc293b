from setuptools import find_packages, setup

package_name = "tf_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy"],
    extras_require={"test": ["pytest"]},
    zip_safe=True,
    maintainer="Terrain-following project maintainers",
    maintainer_email="tf-maintainers@example.com",
    description="ROS helpers shared by the terrain-following nodes: QoS, message packing, parameters",
    license="Apache-2.0",
)
