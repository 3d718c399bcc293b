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
    # The observers' Fast DDS profile (tf_ros.transport), read from the installed package directory.
    package_data={package_name: ["observer_profile.xml"]},
    install_requires=["setuptools", "numpy"],
    extras_require={"test": ["pytest"]},
    zip_safe=False,
    maintainer="Terrain-following project maintainers",
    maintainer_email="tf-maintainers@example.com",
    description="ROS helpers shared by the terrain-following nodes: QoS, message packing, parameters",
    license="Apache-2.0",
)
