"""The one-way layer order of pyproject.toml holds on this tree, and the check catches a wrong import."""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import check_layers  # noqa: E402


def test_every_import_follows_the_layer_order():
    bad = check_layers.check()
    assert not bad, "imports against the layer order:\n" + "\n".join(map(str, bad))


def _copy(tmp_path: Path) -> dict[str, Path]:
    packages = {}
    for name, directory in check_layers.PACKAGES.items():
        packages[name] = tmp_path / name
        shutil.copytree(directory, packages[name], ignore=shutil.ignore_patterns("__pycache__", "*.xml"))
    return packages


def test_an_upward_import_in_a_core_is_reported_with_its_file_and_line(tmp_path):
    packages = _copy(tmp_path)
    bad_file = packages["thor_wbc"] / "dynamics" / "model.py"
    bad_file.write_text(bad_file.read_text() + "\n\ndef _sneak():\n    from thor_wbc.controller import WholeBodyController\n")
    found = check_layers.check(packages)
    assert [(v.path, v.module, v.target) for v in found] == [
        (bad_file, "thor_wbc.dynamics.model", "thor_wbc.controller")], found
    assert str(found[0]).startswith(f"{bad_file}:")


def test_a_core_importing_the_simulator_or_a_sibling_and_an_unlisted_package_are_reported(tmp_path):
    packages = _copy(tmp_path)
    (packages["thor_wbc"] / "wbc" / "cheat.py").write_text("import sim_bridge.core\nfrom ..planning import session\n")
    (packages["thor_wbc"] / "newthing").mkdir()
    (packages["thor_wbc"] / "newthing" / "__init__.py").write_text("")
    found = {(v.module, v.target) for v in check_layers.check(packages)}
    assert found == {("thor_wbc.wbc.cheat", "sim_bridge.core"), ("thor_wbc.wbc.cheat", "thor_wbc.planning"),
                     ("thor_wbc.newthing", "-")}, found


def test_the_architecture_doc_lists_the_layers_of_pyproject():
    rows = [line for line in (ROOT / "docs" / "architecture.md").read_text().splitlines()
            if line.startswith("| ") and line.split("|")[1].strip().isdigit()]
    documented = [sorted(cell.strip().strip("`") for cell in row.split("|")[2].split(",")) for row in rows]
    assert documented == [sorted(layer) for layer in check_layers.load_layers()]
