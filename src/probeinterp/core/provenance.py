"""The code a workflow job's result depends on: its script and the probeinterp modules the script imports,
directly or through one another, with the data files shipped beside them. Snakemake's code trigger reads a
`script:` rule's script alone, not the modules it imports, where the real code is; so a rule passes
`code_digest` of its script as a param, and a change of that code reruns the jobs whose code it is (Snakemake's
`params` rerun trigger).

The digest reads each module's syntax tree without its docstrings: comments, layout and docstrings do not
rerun anything; any other edit does, whether or not it changes a result."""

from __future__ import annotations

import ast
import functools
import hashlib
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parents[1]


def code_digest(script: str | Path, package_dir: str | Path = PACKAGE_DIR) -> str:
    """A SHA-256 digest (its first 16 hex digits) of `script`'s code and of every module of the package at
    `package_dir` it imports, with the package's data (source_files), docstrings left out of the Python files."""
    digest = hashlib.sha256()
    root = Path(package_dir).resolve()
    for path in source_files(script, root):
        name = path.relative_to(root.parent).as_posix() if path.is_relative_to(root) else path.name
        digest.update(f"{name}\0".encode())
        digest.update(_code(path) if path.suffix == ".py" else path.read_bytes())
    return digest.hexdigest()[:16]  # 64 bits: a change is never missed by chance, and the reason line stays short


def source_files(script: str | Path, package_dir: str | Path = PACKAGE_DIR) -> list[Path]:
    """`script`, then, sorted, the package's modules that importing it runs (each imported module, its parent
    packages' __init__.py, and theirs in turn) and the data files of those packages (files in their
    subdirectories that are not packages, e.g. schemas/)."""
    root = Path(package_dir).resolve()
    script = Path(script).resolve()
    if not script.is_file():
        raise FileNotFoundError(f"{script}: no such script, so no code digest for it")
    seen: set[Path] = set()
    pending = [script]
    while pending:
        path = pending.pop()
        if path in seen:
            continue
        seen.add(path)
        modules = (_module_path(name, root) for name in _imports(path, root))
        pending.extend(module for module in modules if module is not None)
    modules = sorted(seen - {script})
    packages = [module.parent for module in modules if module.name == "__init__.py"]
    data = sorted({path for package in packages for path in _data_files(package)})
    return [script, *modules, *data]


def _imports(path: Path, root: Path) -> set[str]:
    """The package's dotted module names that running `path` imports (anywhere in it, functions included),
    with the packages around each (importing a.b.c runs a/__init__.py and a/b/__init__.py)."""
    return _imported(path.read_text(), str(path), _module_name(path, root), path.name == "__init__.py", root.name)


@functools.lru_cache(maxsize=None)
def _imported(text: str, filename: str, own: str | None, is_package: bool, package: str) -> frozenset[str]:
    names: set[str] = set()
    for node in _statements(_parse(text, filename)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                if own is None:
                    continue  # a relative import outside the package imports none of it
                parts = own.split(".")[: own.count(".") + 1 - node.level + is_package]
                base = ".".join(parts + ([node.module] if node.module else []))
            else:
                base = node.module
            names.add(base)
            names.update(f"{base}.{alias.name}" for alias in node.names)  # `from a import b`: b may be a module
    wanted = {name for name in names if name == package or name.startswith(package + ".")}
    return frozenset(".".join(name.split(".")[:depth]) for name in wanted for depth in range(1, name.count(".") + 2))


def _module_name(path: Path, root: Path) -> str | None:
    """`path`'s dotted module name in the package, None outside it."""
    if not path.is_relative_to(root):
        return None
    parts = path.relative_to(root.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _module_path(name: str, root: Path) -> Path | None:
    """The file of the package's module or subpackage `name`; None where `name` is no module (an imported
    function or constant)."""
    base = root.parent.joinpath(*name.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate.resolve()
    return None


def _data_files(package: Path) -> list[Path]:
    """The files in `package`'s subdirectories that are not packages themselves (its shipped data)."""
    return [path for sub in package.iterdir() if sub.is_dir() and not (sub / "__init__.py").exists()
            and sub.name != "__pycache__" for path in sub.rglob("*") if path.is_file()]


def _code(path: Path) -> bytes:
    """A Python file's syntax tree without docstrings, as text: what its code does, not how it reads."""
    return _stripped(path.read_text(), str(path))


@functools.lru_cache(maxsize=None)
def _parse(text: str, filename: str) -> ast.Module:
    """Parsed once a text: the workflow asks for the same modules once a rule."""
    try:
        return ast.parse(text, filename=filename)
    except SyntaxError as err:
        raise SyntaxError(f"{filename}: {err.msg} (line {err.lineno}), so no code digest for it") from err


@functools.lru_cache(maxsize=None)
def _stripped(text: str, filename: str) -> bytes:
    stripped = ast.parse(text, filename=filename)  # a tree of its own: the cached one stays whole
    for node in [stripped, *_statements(stripped)]:
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body \
                and isinstance(node.body[0], ast.Expr) and isinstance(node.body[0].value, ast.Constant) \
                and isinstance(node.body[0].value.value, str):
            node.body = node.body[1:] or [ast.Pass()]
    return ast.dump(stripped).encode()


def _statements(tree: ast.AST):
    """Every statement in `tree`, at any depth of blocks (not inside expressions: a lambda holds no import
    or docstring), a fraction of ast.walk's nodes."""
    pending = [tree]
    while pending:
        node = pending.pop()
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            block = getattr(node, field, None)
            if isinstance(block, list):
                statements = [child for child in block
                              if isinstance(child, (ast.stmt, ast.excepthandler, ast.match_case))]
                yield from (child for child in statements if isinstance(child, ast.stmt))
                pending.extend(statements)
