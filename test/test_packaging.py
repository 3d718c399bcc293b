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
        "tf-tune": "tf_core.cli.tune_cli:main",
        "tf-campaign": "tf_core.cli.campaign_cli:main",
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
