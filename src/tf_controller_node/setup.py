from setuptools import find_packages, setup

package_name = "tf_controller_node"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},
    zip_safe=True,
    maintainer="Terrain-following project maintainers",
    maintainer_email="tf-maintainers@example.com",
    description="Predictive terrain-following controller node",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "tf_controller_node = tf_controller_node.controller_node:main",
        ],
    },
)
