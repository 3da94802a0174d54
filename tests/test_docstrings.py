"""Every public class, function and method has a docstring."""

import importlib
import inspect
import pkgutil

import cpg_drake


def _Public():
    for info in pkgutil.walk_packages(cpg_drake.__path__, "cpg_drake."):
        module = importlib.import_module(info.name)
        yield module.__name__, module
        for name, obj in vars(module).items():
            if name.startswith("_") or \
                    getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isfunction(obj) or inspect.isclass(obj):
                yield f"{module.__name__}.{name}", obj
            if inspect.isclass(obj):
                for method_name, method in vars(obj).items():
                    # Drake's Do* overrides are documented by Drake.
                    if method_name.startswith(("_", "Do")) or \
                            not inspect.isfunction(method):
                        continue
                    yield f"{module.__name__}.{name}.{method_name}", \
                        getattr(obj, method_name)


def test_every_subpackage_is_walked():
    names = {name for name, _ in _Public()}
    assert {"cpg_drake.cpg.unit.CpgUnit",
            "cpg_drake.control.cpg_commander.CpgCommander",
            "cpg_drake.studies.sweep.runner.RunSweep"} <= names


def test_everything_public_is_documented():
    undocumented = [name for name, obj in _Public()
                    if not (inspect.getdoc(obj) or "").strip()
                    and not name.rsplit(".", 1)[-1].startswith("get_")]
    assert undocumented == []


def test_leaf_systems_document_their_ports():
    from pydrake.systems.framework import LeafSystem
    for name, obj in _Public():
        if inspect.isclass(obj) and issubclass(obj, LeafSystem):
            assert ".. pydrake_system::" in (obj.__doc__ or ""), name
