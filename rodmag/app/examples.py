"""Shipped example cases: ``rodmag example --list`` and ``rodmag example NAME``.

The case and sweep files of the source tree's ``examples/`` folder are shipped inside the
package (``rodmag/app/example_cases/``, package data of the wheel; a test keeps the two copies
identical), so that an installed rodmag can put one into the working directory and run it::

    rodmag example s4_magnetic          # writes ./s4_magnetic.toml
    rodmag solve s4_magnetic.toml --out s4
"""

from __future__ import annotations

import tomllib
from importlib.resources import files
from pathlib import Path

__all__ = ["example_names", "list_examples", "example_path", "copy_example"]


def _folder():
    return files("rodmag.app") / "example_cases"


def example_names() -> tuple[str, ...]:
    """Names of the shipped examples (file stems, sorted)."""
    return tuple(sorted(p.name[:-5] for p in _folder().iterdir() if p.name.endswith(".toml")))


def _describe(text: str) -> str:
    """The file's ``description`` (or ``name``), else its first comment line."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError:  # pragma: no cover - shipped files parse (tested)
        data = {}
    if isinstance(data.get("description"), str):
        return data["description"]
    for line in text.splitlines():
        if line.startswith("#"):
            return line.lstrip("# ").strip()
    return str(data.get("name", ""))


def list_examples() -> list[tuple[str, str]]:
    """``(name, one-line description)`` of every shipped example."""
    return [(n, _describe(example_path(n).read_text(encoding="utf-8")))
            for n in example_names()]


def example_path(name: str):
    """The shipped file of example ``name`` (with or without ``.toml``); ValueError naming
    the valid names when there is none."""
    stem = str(name)[:-5] if str(name).endswith(".toml") else str(name)
    if stem not in example_names():
        raise ValueError(f"no example named {name!r}; the examples are: "
                         f"{', '.join(example_names())} (rodmag example --list)")
    return _folder() / f"{stem}.toml"


def copy_example(name: str, dest=".", *, force: bool = False) -> Path:
    """Copy example ``name`` into the folder ``dest`` (default: the working directory).

    Returns the written path. An existing file of that name is refused (FileExistsError)
    unless ``force``; ``dest`` must be an existing folder.
    """
    src = example_path(name)
    folder = Path(dest)
    if not folder.is_dir():
        raise NotADirectoryError(f"destination {str(folder)!r} is not an existing folder")
    target = folder / src.name
    if target.is_symlink():
        raise FileExistsError(f"{str(target)!r} is a symlink; refused (remove it first)")
    if target.exists() and not force:
        raise FileExistsError(f"{str(target)!r} exists; pass --force to overwrite it")
    target.write_text(src.read_text(encoding="utf-8"), encoding="utf-8")
    return target
