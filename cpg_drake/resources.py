"""Where the shipped data lives (models/, installed as cpg_drake.models)."""

from __future__ import annotations

from pathlib import Path


def ModelsDir() -> Path:
    """The models directory: ``cpg_drake.models`` when installed (also as a
    wheel), else the checkout's top-level ``models/``."""
    try:
        from importlib.resources import files
        path = Path(str(files("cpg_drake.models")))
        if (path / "package.xml").exists() or (path / "networks").exists():
            return path
    except (ModuleNotFoundError, TypeError):
        pass
    return Path(__file__).resolve().parent.parent / "models"


def LoadPreset(name: str) -> dict:
    """A shipped preset, ``models/presets/<name>.yaml`` (``paper``, ``v1``,
    ``next``), as plain scenario overrides.

    Raises:
        ValueError: no such preset (naming the shipped ones), or one that
            is not a YAML mapping.
    """
    import yaml
    directory = ModelsDir() / "presets"
    path = directory / f"{name}.yaml"
    if not path.exists():
        names = sorted(p.stem for p in directory.glob("*.yaml"))
        raise ValueError(f"unknown preset {name!r}; the presets are {names}")
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a preset must be a YAML mapping")
    return data
