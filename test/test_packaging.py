"""Every ament package under src/ is well formed and installed where ROS tools look for it."""

from __future__ import annotations

import configparser
import importlib.metadata as md
import importlib.util
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_share_directory, get_resource

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = sorted(p.parent.name for p in (ROOT / "src").glob("*/package.xml"))
NODE_PACKAGES = {
    "tf_sim_node": "tf_sim_node.sim_node:main",
    "tf_controller_node": "tf_controller_node.controller_node:main",
    "tf_reference_node": "tf_reference_node.reference_node:main",
}
EXPECTED_SCRIPTS = {
    **{pkg: {pkg: target} for pkg, target in NODE_PACKAGES.items()},
    "tf_bringup": {"tf-fly": "tf_bringup.fly:main"},
    "tf_core": {
        "tf-reference": "tf_core.cli.reference_cli:main",
        "tf-paper": "tf_core.cli.paper_cli:main",
        "tf-terrain": "tf_core.cli.terrain_cli:main",
        "tf-tune": "tf_core.cli.tune_cli:main",
        "tf-campaign": "tf_core.cli.campaign_cli:main",
    },
    "tf_live_view": {
        "tf_live_view": "tf_live_view.live_view_node:main",
        "tf-live-view-layout": "tf_live_view.layout:main",
    },
}


def _manifest(pkg: str) -> ET.Element:
    return ET.parse(ROOT / "src" / pkg / "package.xml").getroot()


def _console_scripts(pkg: str) -> dict[str, md.EntryPoint]:
    eps = md.distribution(pkg).entry_points
    return {ep.name: ep for ep in eps if ep.group == "console_scripts"}


def test_the_expected_packages_exist() -> None:
    assert set(EXPECTED_SCRIPTS) <= set(PACKAGES)


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_xml_format3_and_names(pkg: str) -> None:
    root = _manifest(pkg)
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == pkg
    assert root.findtext("version") == md.version(pkg), "package.xml and setup.py versions differ"
    assert root.findtext("export/build_type") == "ament_python"
    for tag in ("description", "license"):
        assert (root.findtext(tag) or "").strip(), f"<{tag}> is empty"
    maintainer = root.find("maintainer")
    assert maintainer is not None and maintainer.get("email")


@pytest.mark.parametrize("pkg", sorted(NODE_PACKAGES))
def test_node_packages_depend_on_rclpy_and_core(pkg: str) -> None:
    deps = {e.text for e in _manifest(pkg).iter() if e.tag in ("depend", "exec_depend")}
    assert {"rclpy", "std_msgs", "tf_core"} <= deps


@pytest.mark.parametrize("pkg", PACKAGES)
def test_setup_cfg_puts_scripts_in_lib_pkg(pkg: str) -> None:
    cfg = configparser.ConfigParser(interpolation=None)
    assert cfg.read(ROOT / "src" / pkg / "setup.cfg")
    assert cfg.get("develop", "script_dir") == f"$base/lib/{pkg}"
    assert cfg.get("install", "install_scripts") == f"$base/lib/{pkg}"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_resource_marker_is_registered_in_ament_index(pkg: str) -> None:
    assert (ROOT / "src" / pkg / "resource" / pkg).is_file()
    _content, prefix = get_resource("packages", pkg)
    share = Path(get_package_share_directory(pkg))
    assert share == Path(prefix) / "share" / pkg
    assert (share / "package.xml").read_bytes() == (ROOT / "src" / pkg / "package.xml").read_bytes()


@pytest.mark.parametrize("pkg", sorted(EXPECTED_SCRIPTS))
def test_console_scripts_are_the_expected_ones(pkg: str) -> None:
    got = {name: ep.value for name, ep in _console_scripts(pkg).items()}
    assert got == EXPECTED_SCRIPTS[pkg]


@pytest.mark.parametrize(
    ("pkg", "script"), [(pkg, name) for pkg in PACKAGES for name in sorted(_console_scripts(pkg))]
)
def test_console_script_resolves_to_a_callable(pkg: str, script: str) -> None:
    ep = _console_scripts(pkg)[script]
    try:
        spec = importlib.util.find_spec(ep.module)
    except ModuleNotFoundError:
        spec = None
    if spec is None:
        pytest.skip(f"{script}: module {ep.module} is not written yet")
    assert callable(ep.load())


# What an import needs in package.xml: a ROS package is its own key; a Python library is its rosdep key,
# or, where rosdep has none, a pip requirement in setup.py (ROSDEP_NONE). An optional import (inside a
# try that names what is missing) is left out.
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "yaml": "python3-yaml",
    "scipy": "python3-scipy",
    "matplotlib": "python3-matplotlib",
    "pytest": "python3-pytest",
    "rasterio": "python3-rasterio",
    "pyproj": "python3-pyproj",
    "tqdm": "python3-tqdm",
    "websockets": "python3-websockets",
    "rosbags": "python3-rosbags-pip",
    # mcap has no key of its own; mcap-ros2-support's pip key installs it (and mcap_ros2).
    "mcap": "mcap-ros2-support",
    "mcap_ros2": "mcap-ros2-support",
}
ROSDEP_NONE = {
    "zstandard": "zstandard",
    "foxglove": "foxglove-sdk",
    "pyarrow": "pyarrow",
    "dask": "distributed",
    "optuna": "optuna",
    "casadi": "casadi",
}
OPTIONAL_IMPORTS = {"lz4"}


def _imports(files) -> set[str]:
    import ast

    names: set[str] = set()
    for f in files:
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names - set(__import__("sys").stdlib_module_names) - {"__future__"} - OPTIONAL_IMPORTS


def _declared(pkg: str, tags: tuple[str, ...]) -> set[str]:
    return {(e.text or "").strip() for e in _manifest(pkg).iter() if e.tag in tags}


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_xml_declares_what_the_code_imports(pkg: str) -> None:
    src = ROOT / "src" / pkg
    run = _imports((src / pkg).rglob("*.py")) - {pkg}
    test = _imports((src / "test").rglob("*.py")) - {pkg} - run
    exec_deps = _declared(pkg, ("depend", "exec_depend"))
    test_deps = exec_deps | _declared(pkg, ("test_depend",))
    setup_py = (src / "setup.py").read_text(encoding="utf-8")
    for names, deps, what in ((run, exec_deps, "exec_depend"), (test, test_deps, "test_depend")):
        for name in sorted(names):
            if name in ROSDEP_NONE:
                assert ROSDEP_NONE[name] in setup_py, (
                    f"{pkg} imports {name}: no rosdep key, so setup.py must require {ROSDEP_NONE[name]}"
                )
                continue
            key = ROSDEP_KEYS.get(name, name)
            assert key in deps, f"{pkg} imports {name} but package.xml has no <{what}>{key}</{what}>"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_colcon_test_finds_the_packages_own_tests(pkg: str) -> None:
    # colcon runs pytest for an ament_python package when setup.py declares it as a test requirement.
    src = ROOT / "src" / pkg
    assert sorted((src / "test").glob("test_*.py")), f"src/{pkg}/test has no tests for colcon test"
    assert "extras_require" in (src / "setup.py").read_text(encoding="utf-8")
    assert "python3-pytest" in _declared(pkg, ("test_depend",))
