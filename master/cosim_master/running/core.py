"""The compiled stepping core (core.c) for fixed-step Jacobi and Gauss–Seidel with held inputs:
the step loop's inner steps in C, calling the FMUs' FMI functions directly and writing rows into
a block, back in Python every ``CHUNK`` steps for the recorder's sinks, progress and Ctrl-C.

It is compiled on first use with the machine's C compiler into a cache folder
(``$XDG_CACHE_HOME/cosim_master``, else ``~/.cache/cosim_master``); without a compiler, or for
any other algorithm, input extrapolation, or a slave that is not an FMU, the Python loop runs.
Both give the same numbers (tests/test_core.py).
"""
import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
from ctypes import POINTER, c_double, c_int, c_long, c_uint, c_void_p
from pathlib import Path

import numpy as np

from cosim_master.running.system import CoupledSystem

SOURCE = Path(__file__).with_name("core.c")
CHUNK = 256                     # steps per call: Ctrl-C and progress answer within a fraction of a second


class _Unit(ctypes.Structure):
    _fields_ = [("component", c_void_p), ("get", c_void_p), ("set", c_void_p), ("step", c_void_p), ("fmi3", c_int),
                ("n_in", c_int), ("in_vr", POINTER(c_uint)), ("in_", POINTER(c_double)), ("n_out", c_int),
                ("out_vr", POINTER(c_uint)), ("out", POINTER(c_double)), ("out_start", POINTER(c_double)),
                ("src_unit", POINTER(c_int)), ("src_index", POINTER(c_int)), ("src_latest", POINTER(c_int))]


@functools.cache
def library() -> ctypes.CDLL | None:
    """The compiled core, or None (no C compiler, or it failed): compiled once per source and
    loaded once per process."""
    digest = hashlib.sha256(SOURCE.read_bytes()).hexdigest()[:16]
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "cosim_master"
    target = cache / f"core-{digest}.so"
    if not target.exists():
        compiler = shutil.which("cc")
        if compiler is None:
            return None
        try:
            cache.mkdir(parents=True, exist_ok=True)
            partial = target.with_suffix(f".{os.getpid()}.tmp")
            done = subprocess.run([compiler, "-O2", "-std=c99", "-shared", "-fPIC", "-o", str(partial), str(SOURCE)],
                                  capture_output=True)
            if done.returncode != 0:
                return None
            os.replace(partial, target)
        except OSError:
            return None
    try:
        lib = ctypes.CDLL(str(target))
    except OSError:
        return None
    lib.fixed_steps.restype = c_int
    lib.fixed_steps.argtypes = [POINTER(_Unit), c_int, POINTER(c_int), c_double, c_double, c_long, c_int, c_int,
                                POINTER(c_int), POINTER(c_int), POINTER(c_double), POINTER(c_int), POINTER(c_int),
                                POINTER(c_int)]
    return lib


def _ints(values):
    return (c_int * max(len(values), 1))(*values)


class Core:
    """The system's fixed-step loop in C; ``eligible`` says whether it can take a run."""

    def __init__(self, system: CoupledSystem, algorithm: object, recorded: list, lib: ctypes.CDLL):
        self.system, self.lib = system, lib
        names = list(system.slaves)
        self.names = names
        self.units = (_Unit * len(names))()
        self._keep = []                     # the ctypes arrays the structures point into
        for u, name in enumerate(names):
            port, unit = system.slaves[name].fast_port, self.units[u]
            unit.component, unit.fmi3 = port.component, int(port.fmi3)
            unit.get, unit.set, unit.step = (ctypes.cast(f, c_void_p).value for f in (port.get, port.set, port.step))
            inputs, outputs = system.input_refs[name], system.output_refs.get(name)
            sources, indices = [], []
            for source, index, _, _ in system.feeds[name]:
                sources += [names.index(source)] * len(index)
                indices += [int(i) for i in index]
            latest = [int(algorithm.sequential and system.inputs_at[name] != 0.0)] * len(sources)
            arrays = [_ints(sources), _ints(indices), _ints(latest)]
            out_start = (c_double * max(outputs.n if outputs else 0, 1))()
            self._keep += arrays + [out_start]
            unit.n_in, unit.in_vr, unit.in_ = inputs.n, inputs.vr, inputs.buffer
            unit.src_unit, unit.src_index, unit.src_latest = arrays
            if outputs is not None:
                unit.n_out, unit.out_vr, unit.out, unit.out_start = outputs.n, outputs.vr, outputs.buffer, out_start
        self.order = _ints([names.index(n) for n in system.order])
        columns = [(0, 0)]
        for full in recorded:
            instance, variable = full.split(".", 1)
            coupled = system.outputs[instance] + system.recorded[instance][0]
            columns.append((names.index(instance), coupled.index(variable)))
        self.width = len(columns)
        self.col_unit, self.col_index = _ints([c[0] for c in columns]), _ints([c[1] for c in columns])
        self.rows = np.zeros((CHUNK, self.width))
        self._status = (c_int(), c_int(), c_int())

    @staticmethod
    def eligible(system: CoupledSystem, algorithm: object, recorded: list) -> bool:
        """An algorithm the core can run (``compiled_core``), every input held, every slave an
        FMU with a fast port, every recorded variable read with its FMU's coupling outputs."""
        if not getattr(algorithm, "compiled_core", False) or system.extrapolation != 0:
            return False
        if any(order != 0 for feeds in system.feeds.values() for _, _, _, order in feeds):
            return False
        if not all(getattr(s, "fast_port", None) is not None for s in system.slaves.values()):
            return False
        return all(r.split(".", 1)[0] in system.recorded for r in recorded)

    def run(self, start: float, step: float, k0: int, n: int) -> tuple:
        """Steps k0 … k0 + n − 1: (rows (n', width) of the steps done, None or the failure as
        (slave name, FMI call, status))."""
        failed, call, status = self._status
        done = self.lib.fixed_steps(self.units, len(self.names), self.order, start, step, k0, n, self.width,
                                    self.col_unit, self.col_index,
                                    self.rows.ctypes.data_as(POINTER(c_double)), ctypes.byref(failed),
                                    ctypes.byref(call), ctypes.byref(status))
        if done == n:
            return self.rows[:done], None
        name = self.names[failed.value]
        get, set_, step = self.system.slaves[name].fast_port.calls
        return self.rows[:done], (name, (set_, step, get)[call.value], status.value)

    def commit(self, t: float) -> None:
        """The coupling outputs now in the FMUs' buffers as the system's values at t."""
        system = self.system
        system.commit(t, {n: system.output_refs[n].view[:len(system.outputs[n])].copy() for n in system.outputs})
