from setuptools import find_packages, setup

package_name = "tf_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "pyarrow"],
    extras_require={"test": ["pytest"]},
    zip_safe=True,
    maintainer="Terrain-following project maintainers",
    maintainer_email="tf-maintainers@example.com",
    description="Launcher tf-fly for the terrain-following node suite",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "tf-fly = tf_bringup.fly:main",
        ],
    },
)
