from setuptools import find_packages, setup

package_name = "tf_live_view"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/layouts", ["layouts/flight.json"]),
    ],
    install_requires=["setuptools", "foxglove-sdk"],
    extras_require={"test": ["pytest", "websockets"]},
    zip_safe=True,
    maintainer="Terrain-following project maintainers",
    maintainer_email="tf-maintainers@example.com",
    description="Live view of a running flight in Foxglove (WebSocket protocol, 127.0.0.1)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "tf_live_view = tf_live_view.live_view_node:main",
            "tf-live-view-layout = tf_live_view.layout:main",
        ],
    },
)
