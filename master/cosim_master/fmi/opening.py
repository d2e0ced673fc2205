"""FMUs of either FMI version behind one interface: ``open_slave`` picks the FMI 2.0
(``slave.FmuSlave``) or FMI 3.0 (``fmi3.Fmu3Slave``) implementation by the model description."""
from pathlib import Path
from typing import Callable

from cosim_master.fmi.fmi3_slave import Fmu3Slave
from cosim_master.fmi.fmi2_slave import FmuSlave, read_model


def open_slave(path: Path | str, name: str, model: object = None, log: Callable | None = None) -> FmuSlave:
    """An instance of the FMU at ``path``, named ``name``; ``log`` as for FmuSlave."""
    model = model or read_model(path)
    kind = Fmu3Slave if model.fmiVersion.startswith("3") else FmuSlave
    return kind(path, name, model, log)
