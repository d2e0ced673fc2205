"""FMUs of either FMI version behind one interface: ``open_slave`` picks the FMI 2.0
(``fmi2_slave.FmuSlave``) or FMI 3.0 (``fmi3_slave.Fmu3Slave``) implementation."""
from pathlib import Path
from typing import Callable

from cosim_master.fmi.fmi2_slave import FmuSlave
from cosim_master.fmi.fmi3_slave import Fmu3Slave
from cosim_master.fmi.interface import FmuInterface


def open_slave(path: Path | str, name: str, interface: FmuInterface | None = None,
               log: Callable | None = None) -> FmuSlave:
    """An instance of the FMU at ``path``, named ``name``; ``log`` as for FmuSlave."""
    interface = interface or FmuInterface.read(path)
    return (Fmu3Slave if interface.fmi3 else FmuSlave)(path, name, interface, log)
