#!/usr/bin/env python3
"""Check the one-way import order of the packages (``[tool.thor_wbc.layers]`` in pyproject.toml).

Every module of ``src/thor_wbc`` and ``sim_bridge`` must belong to a layer, and may import
(at module level or inside a function) only from the layers below its own. Prints each
violation as ``file:line: module imports target (layer i -> layer j)`` and exits 1 if any.

    python scripts/check_layers.py
"""
from __future__ import annotations

from stack_env import ensure_stack_env

ensure_stack_env(__name__)   # run directly: re-executed in the stack's environment (scripts/env.sh)

import ast
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"thor_wbc": ROOT / "src" / "thor_wbc", "sim_bridge": ROOT / "sim_bridge"}
"""Top-level package name -> its directory."""


@dataclass(frozen=True)
class Violation:
    path: Path
    line: int
    module: str
    target: str
    text: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.module} imports {self.target} ({self.text})"


def load_layers(pyproject: Path = ROOT / "pyproject.toml") -> list[list[str]]:
    """The layer order, lowest first."""
    return tomllib.loads(pyproject.read_text())["tool"]["thor_wbc"]["layers"]["order"]


def modules(packages: dict[str, Path]) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` file of the packages."""
    found = {}
    for name, directory in packages.items():
        for path in sorted(directory.rglob("*.py")):
            parts = [name, *path.relative_to(directory).with_suffix("").parts]
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


def imported(module: str, path: Path) -> list[tuple[int, str]]:
    """(line, absolute dotted target) of every import in the file (relative ones resolved)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parent + ([base] if base else []))
            out.append((node.lineno, base))
    return out


def layer_of(module: str, layers: list[list[str]]) -> int | None:
    """Index of the layer whose entry is ``module`` or a parent package of it (longest match)."""
    best, where = "", None
    for i, layer in enumerate(layers):
        for entry in layer:
            if (module == entry or module.startswith(entry + ".")) and len(entry) > len(best):
                best, where = entry, i
    return where


def _entry_of(module: str, layers: list[list[str]]) -> str:
    return max((e for layer in layers for e in layer if module == e or module.startswith(e + ".")), key=len)


def check(packages: dict[str, Path] = PACKAGES, layers: list[list[str]] | None = None) -> list[Violation]:
    """Every import that goes sideways or up, and every module outside the layer table."""
    layers = layers if layers is not None else load_layers()
    bad = []
    for module, path in modules(packages).items():
        if module in packages:          # the top-level package's __init__ only re-exports
            continue
        mine = layer_of(module, layers)
        if mine is None:
            bad.append(Violation(path, 1, module, "-", "module in no layer: add it to [tool.thor_wbc.layers]"))
            continue
        for line, target in imported(module, path):
            if target.split(".")[0] not in packages or target in packages:
                continue
            theirs = layer_of(target, layers)
            if theirs is None or theirs > mine or (theirs == mine and _entry_of(target, layers) != _entry_of(module, layers)):
                where = "no layer" if theirs is None else f"layer {theirs}"
                bad.append(Violation(path, line, module, target, f"layer {mine} -> {where}"))
    return bad


def main() -> int:
    bad = check()
    for v in bad:
        print(v)
    print(f"[layers] {len(bad)} violation(s) of the import order in pyproject.toml [tool.thor_wbc.layers]"
          if bad else "[layers] every import follows the layer order")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
