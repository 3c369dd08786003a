"""What the ``qsam`` sub-commands share: the version, the shipped configuration, output checks."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from pathlib import Path


def qsam_version() -> str:
    try:
        return version("qsam")
    except PackageNotFoundError:  # running from a source tree that is not installed
        return "unknown"


def default_config() -> str:
    """The shipped service configuration, configs/service.toml."""
    from tablegen.aircraft import CONFIG_DIR

    return str(Path(CONFIG_DIR) / "service.toml")


def check_output(name: str, path, suffix: str | None = None, inputs=()):
    """An output file checked before any work (tablegen.files.output: writable, none of ``inputs``), with the
    expected ``suffix``; returns the :class:`tablegen.files.Output` (None for no path)."""
    from tablegen.errors import InputRangeError
    from tablegen.files import output

    if path is None:
        return None
    p = Path(path)
    if not p.is_dir() and suffix and p.suffix.lower() != suffix:
        raise InputRangeError(f"{name}: {str(p)!r}; expected a {suffix} file name")
    return output(name, path, inputs=inputs, example="out" + (suffix or ""))
