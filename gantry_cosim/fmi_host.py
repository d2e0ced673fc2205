"""The plain C host (fmi_host.c): compiled with the FMI headers the native FMUs ship, and run on a
two-unit scenario's FMUs, parameters and connections (Gauss–Seidel, the scenario's first unit
first). Used by the tests (native FMUs with no engine installed) and the benchmark (a C floor)."""
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from .native_builder import COMMON, compile_c

SOURCE = Path(__file__).with_name("fmi_host.c")


def compile_host(folder: Path) -> Path:
    """The host's executable in ``folder``; NativeBuildError without a C compiler."""
    program = Path(folder) / "fmi_host"
    compile_c([SOURCE], program, ("-O2", "-std=c99", f"-I{COMMON}"), libraries=("-ldl",))
    return program


def _unpacked(fmu: Path, folder: Path) -> tuple:
    """(the binary, the GUID, {name: (value reference, type letter)}) of a native FMI 2.0 FMU."""
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    refs = {v.get("name"): (int(v.get("valueReference")), next(iter(v)).tag[0].lower())
            for v in root.find("ModelVariables")}
    return next((folder / "binaries").glob("*/*.so")), root.get("guid"), refs


def run_host(program: Path, scenario, outputs: list, folder: Path, wrapper: list = (),
             round_trip: bool = False) -> tuple:
    """Run the base run of ``scenario`` (two units; order[0] steps first) in the C host, with an
    empty environment (``wrapper``: a command to run it under, e.g. valgrind; ``round_trip``:
    take, serialise, read back and set each unit's FMU state halfway); returns (steps,
    stepping seconds, {"unit.variable": final value} for ``outputs``)."""
    leader, follower = scenario.simulation.order      # the host steps its unit 1 first
    units = {follower: 0, leader: 1}
    binaries, guids, refs = {}, {}, {}
    for name in units:
        binaries[name], guids[name], refs[name] = _unpacked(scenario.fmus[name].path, Path(folder) / name)
    arguments = [f"set:{units[name]}:{refs[name][var][1]}:{refs[name][var][0]}:{float(value)!r}"
                 for name, values in scenario.parameters_for("base").items() for var, value in values.items()]
    arguments += [f"link:{units[c.source[0]]}:{refs[c.source[0]][c.source[1]][0]}:"
                  f"{units[c.target[0]]}:{refs[c.target[0]][c.target[1]][0]}" for c in scenario.connections]
    arguments += [f"out:{units[n]}:{refs[n][v][0]}" for n, v in (o.split(".") for o in outputs)]
    arguments += ["state"] if round_trip else []
    sim = scenario.simulation
    done = subprocess.run([*wrapper, str(program), str(binaries[follower]), guids[follower], str(binaries[leader]), guids[leader],
                           repr(sim.stop), repr(sim.step), *arguments], capture_output=True, text=True, timeout=600,
                          env={"PATH": "/usr/bin:/bin"} if wrapper else {})
    if done.returncode:
        raise RuntimeError(f"fmi_host failed (rc {done.returncode}): {done.stderr[-2000:]}")
    lines = done.stdout.split("\n")
    values = {o: float(line.split()[1]) for o, line in zip(outputs, lines[2:])}
    return int(lines[0].split()[1]), float(lines[1].split()[1]), values
