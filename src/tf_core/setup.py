from pathlib import Path

from setuptools import find_packages, setup

package_name = "tf_core"
# The configuration (aircraft, terrain, reference problem, scenarios, node parameters) lives in this
# package, config/ beside setup.py (the repository's top-level config is a symlink to it), and is
# installed as share/tf_core/config, where tf_core.config.config_dir() finds it in a colcon install.
# Every node reads its defaults there, so a build without it is refused here rather than installing
# packages that all fail at start on a missing scenario file.
config = Path("config")
REQUIRED = ("aircraft.yaml", "terrain.yaml", "reference.yaml", "nodes.yaml", "scenarios/case1.yaml")


def _config_files():
    missing = [name for name in REQUIRED if not (config / name).is_file()]
    if missing:
        # An exception, not sys.exit: colcon runs setup.py through distutils' run_setup, which swallows
        # SystemExit's message.
        raise RuntimeError(
            f"tf_core/setup.py: configuration directory {config.resolve()} is missing or incomplete "
            f"(no {', '.join(missing)}); tf_core installs it as share/{package_name}/config and every "
            "node reads its defaults there. Copy the whole package, config/ included."
        )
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
    # rosdep has keys for the first ones (package.xml); pyarrow, dask.distributed, optuna and casadi
    # come from pip only.
    install_requires=[
        "setuptools",
        "numpy",
        "scipy",
        "matplotlib",
        "pyyaml",
        "rasterio",
        "pyproj",
        "tqdm",
        "pyarrow>=14",  # concat_tables(promote_options=...): chunks of an older run assemble
        "distributed",
        "optuna",
        "casadi",
    ],
    extras_require={"test": ["pytest"]},
    zip_safe=True,
    maintainer="Terrain-following project maintainers",
    maintainer_email="tf-maintainers@example.com",
    description="ROS-free core of the terrain-following controller (Lu and Pierson 1995)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "tf-reference = tf_core.cli.reference_cli:main",
            "tf-paper = tf_core.cli.paper_cli:main",
            "tf-terrain = tf_core.cli.terrain_cli:main",
            "tf-tune = tf_core.cli.tune_cli:main",
            "tf-campaign = tf_core.cli.campaign_cli:main",
        ],
    },
)
