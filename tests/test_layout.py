"""The package's import rules (each sub-package's docstring): read from the source by AST, nothing runs."""

import ast
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Which parts of the package each part may import. kernels/ installs as warp_regail.kernels.
ALLOWED = {
    "kernels": {"kernels"},
    "assets": {"assets", "errors"},
    "sim": {"sim", "assets", "kernels", "errors"},
    "task": {"task", "sim", "assets", "kernels", "errors"},
    "learn": {"learn", "errors"},
    "io": {"io", "sim", "assets", "errors"},
}
# Third-party modules a part may not touch at all: learn/ is torch only, assets/ has no device.
FORBIDDEN_EXTERNAL = {"learn": {"warp"}, "assets": {"warp", "torch"}}


def package_files():
    for top, prefix in (("warp_regail", "warp_regail"), ("kernels", "warp_regail.kernels")):
        for directory, _, names in os.walk(os.path.join(ROOT, top)):
            for name in names:
                if name.endswith(".py"):
                    path = os.path.join(directory, name)
                    relative = os.path.relpath(path, os.path.join(ROOT, top))[:-3].replace(os.sep, ".")
                    module = prefix if relative == "__init__" else f"{prefix}.{relative.removesuffix('.__init__')}"
                    yield path, module, name == "__init__.py"


def part_of(module: str) -> str | None:
    """'warp_regail.sim.model' -> 'sim'; modules at the top of the package have no part."""
    pieces = module.split(".")
    return pieces[1] if pieces[0] == "warp_regail" and len(pieces) > 1 and pieces[1] in ALLOWED else None


def imports(path: str, module: str, is_package: bool):
    """(line, absolute module name) of every import in a file, relative ones resolved."""
    package = module if is_package else module.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(open(path).read(), path)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            if target == "warp_regail":  # "from .. import sim" imports a part
                for alias in node.names:
                    yield node.lineno, f"{target}.{alias.name}"
            else:
                yield node.lineno, target


def violations(files) -> list:
    found = []
    for path, module, is_package in files:
        part = part_of(module)
        if part not in ALLOWED:
            continue
        for line, target in imports(path, module, is_package):
            pieces = target.split(".")
            if pieces[0] == "warp_regail" and len(pieces) > 1:
                other = pieces[1]
                known = other in ALLOWED or other in {"tools", "runner", "config", "errors"}
                if known and other not in ALLOWED[part]:
                    found.append(f"{os.path.relpath(path, ROOT)}:{line} imports {target} "
                                 f"({part}/ may import only {', '.join(sorted(ALLOWED[part]))})")
            elif pieces[0] in FORBIDDEN_EXTERNAL.get(part, ()):
                found.append(f"{os.path.relpath(path, ROOT)}:{line} imports {target} ({part}/ may not use {pieces[0]})")
    return found


def test_every_module_keeps_its_part_import_rules():
    assert violations(list(package_files())) == []


@pytest.mark.parametrize("part, planted, offending", [
    ("learn", "from ..sim.simulator import Simulator\n", "warp_regail.sim.simulator"),
    ("learn", "import warp as wp\n", "warp"),
    ("assets", "from ..task import env\n", "warp_regail.task"),
    ("sim", "from ..learn.ppo import PPO\n", "warp_regail.learn.ppo"),
    ("task", "from .. import runner\n", "warp_regail.runner"),
])
def test_a_planted_violation_is_reported_with_its_file_line_and_import(tmp_path, part, planted, offending):
    path = tmp_path / "planted.py"
    path.write_text('"""A module planted to break the rules."""\n\n' + planted)
    found = violations([(str(path), f"warp_regail.{part}.planted", False)])
    assert len(found) == 1 and f"planted.py:3 imports {offending}" in found[0], found


def test_an_install_outside_the_checkout_carries_every_module(tmp_path):
    """pip's install of setup.py, imported away from the source tree: every module of the package is there."""
    import shutil
    import subprocess
    import sys

    source, target = tmp_path / "source", tmp_path / "site"  # a copy: a build/ left in the checkout would hide omissions
    for name in ("warp_regail", "kernels", "characters"):
        shutil.copytree(os.path.join(ROOT, name), source / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(os.path.join(ROOT, "setup.py"), source / "setup.py")
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", "--target", str(target), str(source)],
                   check=True, capture_output=True)
    missing = [module for _, module, _ in package_files()
               if not (target / (module.replace(".", os.sep) + ".py")).exists()
               and not (target / module.replace(".", os.sep) / "__init__.py").exists()]
    assert missing == []
    characters = target / "warp_regail" / "characters"
    assert (characters / "humanoid.xml").exists() and (characters / "humanoid_walk.json").exists()
