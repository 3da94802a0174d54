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
