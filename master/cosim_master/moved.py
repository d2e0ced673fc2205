"""The module paths of the previous release, still importable for one more: each old module is
the union of the modules its contents moved to, made on first import with a DeprecationWarning
that names them (docs/architecture.md has the new layout). Nothing in this repository imports
an old path; ``tests/test_architecture.py`` checks that each still resolves. (The old
``cosim_master.scenario`` and ``cosim_master.results`` are packages now; their faces hand on
the old names.)"""
import importlib
import importlib.abc
import importlib.util
import sys
import types
import warnings

MOVED = {
    "cosim_master.slave": ("cosim_master.fmi.fmi2_slave", "cosim_master.fmi.interface", "cosim_master.fmi.unpacked"),
    "cosim_master.fmi3": ("cosim_master.fmi.fmi3_slave",),
    "cosim_master.fmu": ("cosim_master.fmi.opening",),
    "cosim_master.schema": ("cosim_master.scenario.schema",),
    "cosim_master.expressions": ("cosim_master.scenario.expressions",),
    "cosim_master.limits": ("cosim_master.scenario.limits",),
    "cosim_master.schemes": ("cosim_master.running.schemes", "cosim_master.scenario.model"),
    "cosim_master.system": ("cosim_master.running.system",),
    "cosim_master.algorithms": ("cosim_master.running.algorithms",),
    "cosim_master.adaptive": ("cosim_master.running.adaptive",),
    "cosim_master.core": ("cosim_master.running.core",),
    "cosim_master.execution": ("cosim_master.running.execution", "cosim_master.running.session",
                               "cosim_master.running.stepping", "cosim_master.results.run_result"),
    "cosim_master.recording": ("cosim_master.results.recording",),
    "cosim_master.plotting": ("cosim_master.results.plotting",),
    "cosim_master.error_estimate": ("cosim_master.results.error_estimate",),
    "cosim_master.validation": ("cosim_master.studies.validation", "cosim_master.studies.validation_report"),
    "cosim_master.stability": ("cosim_master.studies.stability",),
    "cosim_master.sweep": ("cosim_master.studies.sweep",),
    "cosim_master.runner": ("cosim_master.studies.runner",),
    "cosim_master.export": ("cosim_master.interop.export",),
    "cosim_master.engines": ("cosim_master.interop.engines",),
    "cosim_master.describe": ("cosim_master.interop.describe",),
}


class _Moved(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds an old path of MOVED and fills its module from the new ones."""

    def find_spec(self, name, path=None, target=None):
        return importlib.util.spec_from_loader(name, self) if name in MOVED else None

    def create_module(self, spec):
        return types.ModuleType(spec.name)

    def exec_module(self, module):
        targets = MOVED[module.__name__]
        warnings.warn(f"{module.__name__} moved to {', '.join(targets)}", DeprecationWarning, stacklevel=2)
        for target in targets:
            for key, value in vars(importlib.import_module(target)).items():
                if not key.startswith("__"):
                    module.__dict__.setdefault(key, value)


def install(more: dict | None = None) -> None:
    """Let the old paths resolve (the finder is installed once per process); ``more``: an
    application's own {old path: (new modules, ...)}."""
    MOVED.update(more or {})
    if not any(isinstance(finder, _Moved) for finder in sys.meta_path):
        sys.meta_path.append(_Moved())
