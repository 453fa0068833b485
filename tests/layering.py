"""Static import graph of the project's own code (every import statement, lazy ones too)."""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("shearer_core", "shearer_codegen", "shearer_host", "shearer_studies", "shearer_cli")


def imported_modules(path: Path, package: str | None = None) -> set:
    """Absolute names of every module `path` imports, anywhere in the file.

    package: the dotted package the file belongs to (resolves relative imports)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            names.add(module)
            # `from pkg import sub` may import a submodule
            names.update(f"{module}.{alias.name}" for alias in node.names)
    return names


def package_of(path: Path) -> str:
    """The dotted package a first-party file belongs to (what its relative imports start from)."""
    return ".".join(path.relative_to(ROOT).parts[:-1])


def first_party_files():
    for name in PACKAGES:
        yield from sorted((ROOT / name).rglob("*.py"))


def core_closure(files) -> set:
    """shearer_core module names (without the package prefix, "__init__" for the
    package) that importing `files` loads, following shearer_core's own imports."""
    todo, seen = [], set()
    core = ROOT / "shearer_core"

    def visit(names):
        for name in names:
            if name == "shearer_core" or name.startswith("shearer_core."):
                seen.add("__init__")
                module = name.split(".")[1] if "." in name else None
                if module and (core / f"{module}.py").exists() and module not in seen:
                    seen.add(module)
                    todo.append(core / f"{module}.py")

    for path in files:
        visit(imported_modules(path, ""))
    while todo:
        path = todo.pop()
        visit(imported_modules(path, "shearer_core"))
    return seen
