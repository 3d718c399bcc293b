from pathlib import Path

from setuptools import find_packages, setup

package_name = "tf_core"
# The repository's config/ (aircraft, terrain, reference, scenarios, node parameters) is installed as
# share/tf_core/config, where tf_core.config.config_dir() finds it in a colcon install.
config = Path("../../config")


def _config_files():
    if not config.is_dir():
        return []
    dirs = [config, *sorted(p for p in config.rglob("*") if p.is_dir())]
    return [
        (
            f"share/{package_name}/config" + ("" if d == config else f"/{d.relative_to(config)}"),
            [str(f) for f in sorted(d.iterdir()) if f.is_file()],
        )
        for d in dirs
    ]


setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        *_config_files(),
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
            "tf-tune = tf_core.cli.tune_cli:main",
            "tf-campaign = tf_core.cli.campaign_cli:main",
        ],
    },
)
