"""The payload's RK4 step, re-anchoring and outputs compiled from kernel.c (built into the FMU
by ``gantry-cosim build-fmus``; the FMU finds and loads it), called through ctypes; the Python
of integrator.py is the reference and the fallback when there is no library. Both give the
same state, bit for bit (tests/test_kernels.py)."""
import ctypes
from pathlib import Path

from .dynamics import GirderPoint, PayloadParameters
from .integrator import Force

SOURCE = Path(__file__).with_name("kernel.c")
_DOUBLES = ctypes.POINTER(ctypes.c_double)
_State = ctypes.c_double * 10


def declare(library: ctypes.PyDLL) -> ctypes.PyDLL:
    """``library`` (kernel.c compiled, loaded as a PyDLL: it holds the GIL, so instances that
    share buffers cannot race) with its functions' signatures declared."""
    library.payload_rk4.restype = None
    library.payload_rk4.argtypes = [_DOUBLES, _DOUBLES, ctypes.c_double, ctypes.c_double, _DOUBLES, _DOUBLES,
                                    ctypes.c_int, _DOUBLES]
    library.payload_free_steps.restype = ctypes.c_int
    library.payload_free_steps.argtypes = [_DOUBLES, _DOUBLES, ctypes.c_double, ctypes.c_double, ctypes.c_int,
                                           _DOUBLES, _DOUBLES, _DOUBLES]
    library.payload_reanchor.restype = None
    library.payload_reanchor.argtypes = [_DOUBLES] * 5
    library.payload_observables.restype = None
    library.payload_observables.argtypes = [_DOUBLES, _DOUBLES, ctypes.c_double, _DOUBLES, _DOUBLES, ctypes.c_double,
                                            _DOUBLES, _DOUBLES]
    return library


class CompiledPayload:
    """For the parameters ``p``, computed by the library: ``integrator.rk4`` (calling the
    object), the mode-0 path of ``integrator._contact_step`` over a piece of a step
    (``free_steps``), ``dynamics.reanchor`` (``reanchor``) and ``PayloadModel.observables``
    (``observables``)."""

    def __init__(self, library: ctypes.PyDLL, p: PayloadParameters):
        self._call = library.payload_rk4
        self._free = library.payload_free_steps
        self._reanchor = library.payload_reanchor
        self._observables = library.payload_observables
        self._old, self._new = (ctypes.c_double * 6)(), (ctypes.c_double * 6)()
        self._datum, self._observed = (ctypes.c_double * 2)(), (ctypes.c_double * 16)()
        self._p = (ctypes.c_double * 9)(p.m_T, p.m_p, p.l_p, p.k, p.g, p.x_min, p.x_max, p.k_b, p.c_b)
        self._y, self._out = _State(), _State()
        self._force = (ctypes.c_double * 2)()
        self._girder = (ctypes.c_double * 6)()
        self._held = None

    def _hold(self, girder, force=None):
        if girder is not self._held:
            self._girder[0:3], self._girder[3:6] = girder.a0, girder.slope
            self._held = girder
        if force is not None:
            self._force[0], self._force[1] = force.value, force.omega

    def __call__(self, p: PayloadParameters, y: list, t: float, h: float, force: Force, girder: GirderPoint,
                 mode: int) -> list:
        self._hold(girder, force)
        self._y[:] = y
        self._call(self._p, self._y, t, h, self._force, self._girder, mode, self._out)
        return self._out[:]

    def free_steps(self, y: list, a: float, b: float, n: int, force: Force, girder: GirderPoint) -> list | None:
        """The state after [a, b] in n RK4 steps, or None if an end buffer starts to push."""
        self._hold(girder, force)
        self._y[:] = y
        if self._free(self._p, self._y, a, b, n, self._force, self._girder, self._out):
            return None
        return self._out[:]

    def reanchor(self, p: PayloadParameters, y: list, old: tuple, new: tuple) -> list:
        self._old[0:3], self._old[3:6] = old
        self._new[0:3], self._new[3:6] = new
        self._y[:] = y
        self._reanchor(self._p, self._y, self._old, self._new, self._out)
        return self._out[:]

    def observables(self, y: list, f_drive: float, girder: GirderPoint, anchor: tuple, height: float,
                    datum: tuple) -> list:
        """``PayloadModel.observables`` of that state (a list of 16)."""
        self._hold(girder)
        self._old[0:3], self._old[3:6] = anchor
        self._datum[0], self._datum[1] = datum
        self._y[:] = y
        self._observables(self._p, self._y, f_drive, self._girder, self._old, height, self._datum, self._observed)
        return self._observed[:]
