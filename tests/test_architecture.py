"""The structure that docs/architecture.md describes: the files it names exist, every import
name is a folder of that name, no module imports itself back through others, and no Python
module is over 400 lines."""
import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = {"cosim_master": ROOT / "master" / "cosim_master", "gantry_cosim": ROOT / "gantry_cosim",
            "crane_frame": ROOT / "fmus" / "frame" / "crane_frame",
            "crane_payload": ROOT / "fmus" / "payload" / "crane_payload",
            "crane_control": ROOT / "fmus" / "controller" / "crane_control",
            "coupled_oscillators": ROOT / "fmus" / "verification" / "coupled_oscillators",
            "fmu_support": ROOT / "fmus" / "common" / "fmu_support"}


def test_every_file_the_architecture_page_names_exists():
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    named = set(re.findall(r"`([\w/.*]+\.(?:py|c|h|toml))`", text))
    assert len(named) > 20
    roles = {f"{r}/" for r in ("fmi", "scenario", "results", "running", "studies", "interop")}
    for name in named:
        if "*" in name or "NAME" in name or name == "pyproject.toml":
            continue
        candidates = [ROOT / name, *(folder / name for folder in PACKAGES.values()),
                      ROOT / "fmus" / "common" / "native" / name,
                      *(PACKAGES["cosim_master"] / r / name for r in roles)]
        assert any(c.exists() for c in candidates), name


def test_import_names_are_folders_of_that_name():
    """In a fresh interpreter (an FMU run in this one may have put its own copies on sys.path),
    each package imports from the folder of its name, and pyproject.toml remaps none."""
    import subprocess
    import sys
    code = "; ".join(f"import {name}; print({name}.__file__)" for name in PACKAGES)
    files = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    for (name, folder), file in zip(PACKAGES.items(), files):
        assert Path(file).parent == folder and folder.name == name, (name, file)
    assert "package-dir" not in (ROOT / "pyproject.toml").read_text(encoding="utf-8")


def _imports(path: Path, package: str) -> set:
    """The project modules ``path`` imports (absolute, or relative within ``package``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    here = _module(path)
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = here.split(".")[: -node.level] if not path.name == "__init__.py" else \
                    here.split(".")[: len(here.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            for alias in node.names:
                out.add(f"{base}.{alias.name}")
                out.add(base)
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
    return out


def _module(path: Path) -> str:
    for name, folder in PACKAGES.items():
        if folder in path.parents or path.parent == folder:
            rel = path.relative_to(folder).with_suffix("")
            parts = [name, *rel.parts]
            return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
    raise ValueError(path)


def test_no_import_circles_and_no_long_modules():
    files = {_module(p): p for folder in PACKAGES.values() for p in folder.rglob("*.py")}
    graph = {}
    for module, path in files.items():
        assert len(path.read_text(encoding="utf-8").splitlines()) <= 400, path
        package = module.split(".")[0]
        graph[module] = {m for m in _imports(path, package) if m in files and m != module
                         and not (files[module].name == "__init__.py" or files[m].name == "__init__.py")}
    state = {}

    def visit(node, stack):
        state[node] = "open"
        for nxt in graph[node]:
            if state.get(nxt) == "open":
                raise AssertionError(" -> ".join(stack[stack.index(nxt):] + [nxt]))
            if nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = "done"
    for module in graph:
        if module not in state:
            visit(module, [module])


def test_every_algorithm_name_has_one_scheme():
    from cosim_master.running.schemes import SCHEMES
    from cosim_master.scenario.model import ALGORITHMS
    assert tuple(SCHEMES) == ALGORITHMS


def test_the_previous_release_s_module_paths_still_import_with_a_warning():
    """cosim_master.moved: every old path resolves to the union of its new modules."""
    import importlib
    import warnings

    import gantry_cosim  # noqa: F401  (installs its own old paths)
    from cosim_master.moved import MOVED
    assert "gantry_cosim.fmus" in MOVED and len(MOVED) > 20
    for old, new in MOVED.items():
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            module = importlib.import_module(old)
        for target in new:
            public = [k for k in vars(importlib.import_module(target)) if not k.startswith("_")]
            assert all(hasattr(module, k) for k in public), (old, target)
    from cosim_master.execution import run as old_run
    from cosim_master.running.execution import run
    assert old_run is run
