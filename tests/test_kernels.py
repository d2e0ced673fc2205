"""The compiled steps (kernel.c of each model) against their numpy/Python reference, and the
reduced frame against the full one. The libraries are compiled into a temporary folder with
the same command build-fmus uses; without a C compiler these tests skip."""
import ctypes
import shutil

import numpy as np
import pytest

from crane_frame import FrameModel, GantryGeometry, generalized_alpha, riding_load
from crane_frame import kernel as frame_kernel
from crane_payload import GirderPoint, PayloadModel, PayloadParameters
from crane_payload import kernel as payload_kernel
from gantry_cosim.fmu_builder import compile_kernel
from gantry_cosim.native_builder import COMPILER, LIBRARY_FLAGS, compile_c

pytestmark = pytest.mark.skipif(shutil.which(COMPILER) is None, reason="no C compiler")
MESH = GantryGeometry().mesh()
LOAD = np.array([10.0, -1.2e4, 5.0])


@pytest.fixture(scope="module")
def libraries(tmp_path_factory):
    folder = tmp_path_factory.mktemp("kernels")
    out = {}
    for name, module in (("frame", frame_kernel), ("payload", payload_kernel)):
        target = folder / f"{name}.so"
        assert compile_kernel(module.SOURCE, target) is None
        out[name] = module.declare(ctypes.PyDLL(str(target)))
    return out


def relative(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(np.asarray(b))))


def _frame_run(model, steps=3000):
    """A trolley moving along the girder under a varying load on an elastic cable; returns the
    last state and the largest relative difference source: every trolley point."""
    state = model.initial_state(1.0, 0.6, 0.2, LOAD)
    stiffness, reference = riding_load(2.5e5, 100.0, 1e4, -1e-3, 1e-5)
    points = []
    for k in range(steps):
        load = (10.0 * np.sin(0.01 * k), -1.2e4 + 500.0 * np.sin(0.03 * k), 5.0)
        state, point = model.step(state, 0.005, 1.0 + 0.003 * k, 0.6, 0.2, load, stiffness, reference)
        points.append(np.concatenate([point.s, point.sd, point.a0, point.slope, point.curvature]))
    return state, np.array(points)


@pytest.mark.parametrize("zeta, n_modes", [(0.0, 0), (0.02, 0), (0.0, 40)])
def test_the_compiled_frame_step_equals_numpy(libraries, zeta, n_modes):
    """3000 steps (15 s) of a moving, elastically loaded trolley, each quantity (s, ṡ, a⁰, s',
    s'') against the range of its 3-vector over the run. The two differ in the order of
    summation only (numpy's BLAS sums in blocks, the kernel through the element's twelve
    DOFs), and the recurrence carries that round-off on: measured up to 1.6e-12 (ṡ, full
    frame) and 9.3e-12 (a⁰, 40 modes, whose static correction the two paths also solve in
    different ways), 6e-12 on the modal state; a wrong term would differ by more than 1e-6.
    Hence 2e-11, not the issue's 1e-12 (docs/performance.md)."""
    reference = FrameModel(MESH, zeta=zeta, n_modes=n_modes)
    compiled = FrameModel(MESH, zeta=zeta, n_modes=n_modes, library=libraries["frame"])
    (a, pa), (b, pb) = _frame_run(reference), _frame_run(compiled)
    for group in range(5):
        columns = slice(3 * group, 3 * group + 3)
        assert relative(pb[:, columns], pa[:, columns]) < 2e-11, group
    assert relative(b.x, a.x) < 2e-11
    assert compiled.energy(b) == pytest.approx(reference.energy(a), rel=1e-12)
    assert compiled.midpoint(b) == pytest.approx(reference.midpoint(a), rel=1e-12, abs=1e-15)
    assert b.dissipated == pytest.approx(a.dissipated, rel=1e-12, abs=1e-12)


def _payload_run(library, profile, steps=4000):
    unit = PayloadModel(PayloadParameters(profile=profile, bb_distance=12.2), library=library)
    rows = []
    for k in range(steps):
        unit.take_girder(GirderPoint((0.0, -1e-3 * (1 + 0.1 * (k % 7)), 1e-5), (0.0, 1e-4, 0.0), (0.01, 0.02, 0.0),
                                     (1e-4, 2e-4, 0.0)))
        unit.step(0.005 * k, 0.005)
        rows.append(list(unit.y) + unit.observables())
    return np.array(rows), unit


@pytest.mark.parametrize("profile", [1, 2])
def test_the_compiled_payload_step_is_the_python_one(libraries, profile):
    """The C mirrors the Python operation for operation (no sums to reorder): the same state,
    bit for bit, over 20 s, with the girder point moving every step (re-anchoring) and, for the
    bang-bang drive past x_max, three end-buffer contacts located by bisection (the point's
    axial velocity stays 0 while its held a⁰_u predicts 5e-5 m/s more each step, and the trolley
    keeps its own speed along x, so it arrives slower). The outputs agree to an ulp (Python
    squares with pow(), C multiplies: one energy value differs)."""
    (a, unit_a), (b, unit_b) = _payload_run(None, profile), _payload_run(libraries["payload"], profile)
    assert np.array_equal(a[:, :10], b[:, :10])
    assert np.allclose(a[:, 10:], b[:, 10:], rtol=1e-15, atol=0.0)
    assert [(c.start, c.peak) for c in unit_a.contacts.events] == [(c.start, c.peak) for c in unit_b.contacts.events]
    assert len(unit_a.contacts.events) == (3 if profile == 1 else 0)


def test_the_compiled_slack_bounce_is_the_python_one(libraries):
    """A payload that bounces past the cable's unstretched length and is caught again (3 static
    stretches down, θ0 = 0.3): the steps cut where the cable slackens and where it is taut again
    are the same in C, bit for bit, over 2 s (the C's free path hands such a step to the contact
    path, as it does a buffer's)."""
    def bounce(library):
        p = PayloadParameters(profile=0, x_T0=6.0, theta0=0.3, phi0=0.1)
        unit = PayloadModel(PayloadParameters(**{**p.__dict__, "delta0": 3.0 * p.static_stretch}), library=library)
        rows = []
        for k in range(400):
            unit.take_girder(GirderPoint())
            unit.step(0.005 * k, 0.005, coupled=False)
            rows.append(list(unit.y))
        return np.array(rows)
    a, b = bounce(None), bounce(libraries["payload"])
    assert a[:, 3].min() < -0.1 and np.array_equal(a, b)


def test_missing_or_broken_libraries_mean_the_reference_path(tmp_path, monkeypatch):
    """An FMU finds its compiled step on sys.path (its resources folder); none there, or one
    that does not load, means the numpy/Python path."""
    from fmu_support import COMPILED, compiled_library
    (tmp_path / "broken_package").mkdir()
    (tmp_path / "broken_package" / COMPILED).write_text("not a library")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert compiled_library("absent_package") is None
    assert compiled_library("broken_package") is None


@pytest.mark.parametrize("n_modes", [5, 20, 80])
def test_the_reduced_frame_keeps_the_static_deflection_exact(n_modes):
    """Retained modes plus the residual flexibility K⁻¹ − Φ Ω⁻² Φᵀ give K⁻¹ at the trolley
    point, whatever N. The full model's deflection comes from its dense eigenbasis, the reduced
    one's from a sparse LU solve: they agree to the eigenbasis' round-off (2e-9 measured)."""
    full, reduced = FrameModel(MESH), FrameModel(MESH, n_modes=n_modes)
    for x in (0.3, 3.1, 6.0, 9.7):
        exact = full.static_deflection(x, (100.0, -1.2e4, 300.0))
        assert relative(reduced.static_deflection(x, (100.0, -1.2e4, 300.0)), exact) < 1e-8
    assert reduced.omega == pytest.approx(full.omega[:n_modes], rel=1e-8)       # sparse against dense


def test_the_reduced_frame_follows_the_full_one_under_a_moving_load(libraries):
    """40 of the 330 modes: the girder point under a moving, elastically loaded trolley within
    1 % of the full model (the modes above 50 Hz answer quasi-statically; measured 0.4 %),
    and the midpoint within 0.2 % (measured 0.05 %)."""
    full = FrameModel(MESH, library=libraries["frame"])
    reduced = FrameModel(MESH, n_modes=40, library=libraries["frame"])
    (a, pa), (b, pb) = _frame_run(full), _frame_run(reduced)
    assert relative(pb[:, 1], pa[:, 1]) < 1e-2                 # s_v
    assert relative(reduced.midpoint(b), full.midpoint(a)) < 2e-3


def test_a_reduced_frame_asks_for_a_sensible_number_of_modes():
    with pytest.raises(ValueError, match="n_modes = 400"):
        FrameModel(MESH, n_modes=400)


# --- the frame's set-up in C (crane_frame/setup.c and the physics it uses: the native FMU's) ---
_D, _I, _P = ctypes.c_double, ctypes.c_int, ctypes.POINTER(ctypes.c_double)


class _Section(ctypes.Structure):
    _fields_ = [(k, _D) for k in ("A", "Iy", "Iz", "J", "E", "G", "rho")]


class _Parameters(ctypes.Structure):
    _fields_ = [("span", _D), ("height", _D), ("base", _D), ("n_girder", _I), ("n_leg", _I), ("girder", _Section),
                ("leg", _Section), ("clamped_feet", _I), ("m_T", _D), ("zeta", _D), ("rho_inf", _D), ("g", _D),
                ("rho_inf_high", _D), ("f_high", _D), ("rigid", _I), ("n_modes", _I)]


class _Frame(ctypes.Structure):       # setup.h's Frame, field for field
    _fields_ = ([("n", _I), ("n_free", _I), ("elements", _I), ("span", _D), ("m_T", _D), ("g", _D)]
                + [(k, _D * 2) for k in ("alpha_m", "alpha_f", "beta", "gamma")]
                + [("high", _I), ("damped", _I), ("rigid", _I)]
                + [(k, _P) for k in ("omega2", "c", "phi", "poly", "x0", "length", "EIz", "cp", "cp_curvature")]
                + [("cp_EIz", _D)] + [(k, _P) for k in ("R", "Rm", "feet", "frequencies_hz")])


@pytest.fixture(scope="module")
def setup_library(tmp_path_factory):
    from gantry_cosim.native_builder import SOURCE, SOURCES
    target = tmp_path_factory.mktemp("setup") / "setup.so"
    physics = [SOURCE / s for s in SOURCES["FlexibleFrame"] if s.startswith("frame/crane_frame/") and s.endswith(".c")]
    compile_c(physics, target, LIBRARY_FLAGS)
    library = ctypes.CDLL(str(target))
    library.frame_new.restype = ctypes.POINTER(_Frame)
    library.frame_free.argtypes = [ctypes.POINTER(_Frame)]
    return library


def _c_frame(library, zeta=0.0, n_modes=0, clamped=False, mesh=(24, 8)):
    g = GantryGeometry(n_girder=mesh[0], n_leg=mesh[1])
    section = lambda s: _Section(s.A, s.Iy, s.Iz, s.J, s.E, s.G, s.rho)       # noqa: E731
    p = _Parameters(g.span, g.height, g.base, mesh[0], mesh[1], section(g.girder), section(g.leg), int(clamped),
                    50.0, zeta, 0.9, 9.81, 0.7, 30.0, 0, n_modes)
    why = ctypes.create_string_buffer(256)
    frame = library.frame_new(ctypes.byref(p), why)
    assert frame, why.value
    return frame


@pytest.mark.parametrize("zeta, n_modes, clamped, mesh, lowest", [
    (0.0, 0, False, (24, 8), 3e-11), (0.02, 0, True, (24, 8), 3e-11), (0.0, 20, False, (24, 8), 3e-11),
    (0.0, 40, False, (96, 32), 3e-9)])
def test_the_c_set_up_of_the_frame_equals_numpys(setup_library, zeta, n_modes, clamped, mesh, lowest):
    """Frequencies, damping, the point interpolation and the girder's modal flexibility
    Φ_e Ω⁻² Φ_eᵀ (free of the modes' signs) against FrameModel's; the reduced frame's
    residual blocks too; the 224-element mesh through the profile (skyline.c's Lanczos).
    Tolerances: the two round K's entries differently (their sums in other orders), which moves
    the lowest eigenvalue by 1e-11 of itself on the default mesh and 1e-9 on the 224-element one
    (its stiffness spans 13 decades; reversing numpy's own element order moves a 1000-element
    mesh's by 6e-8); C's dense and profile solvers agree to 1e-15 on the same matrices. The
    inverse problem both solve gives the highest modes, which the integrator damps, to about
    round-off times ω_max²/ω_min² (1e-8)."""
    frame_p = _c_frame(setup_library, zeta, n_modes, clamped, mesh)
    f = frame_p.contents
    mesh = GantryGeometry(n_girder=mesh[0], n_leg=mesh[1], clamped_feet=clamped).mesh()
    model = FrameModel(mesh, zeta=zeta, n_modes=n_modes)
    n, elements = f.n, f.elements
    assert n == model.n_modes and elements == len(mesh.girder_elements)
    omega2 = np.ctypeslib.as_array(f.omega2, (n,))
    assert np.max(np.abs(omega2 / model.integrator.omega2 - 1)) < 1e-8
    assert np.max(np.abs(omega2[:10] / model.integrator.omega2[:10] - 1)) < lowest
    np.testing.assert_allclose(np.ctypeslib.as_array(f.c, (n,)), model.integrator.c, rtol=1e-8, atol=0)
    i = model.integrator                       # the two bands of generalized-alpha parameters: 0.9, 0.7
    assert f.high == i.high
    bands = generalized_alpha(np.array([0.9, 0.7]))
    for name, band in zip(("alpha_m", "alpha_f", "beta", "gamma"), bands):
        np.testing.assert_allclose(list(getattr(f, name)), band, rtol=1e-15)
        assert np.all(getattr(i, name)[:i.high] == band[0]) and np.all(getattr(i, name)[i.high:] == band[1])
    poly = np.ctypeslib.as_array(f.poly, (elements, 432))
    assert relative(poly, model._girder_poly.reshape(elements, -1)) < 1e-13
    phi = np.ctypeslib.as_array(f.phi, (elements, n, 12))
    mine = np.einsum("enk,n,enl->ekl", phi, 1 / omega2, phi)
    theirs = np.einsum("ekn,n,eln->ekl", model._girder_phi, 1 / model.integrator.omega2, model._girder_phi)
    assert relative(mine, theirs) < 10 * lowest
    if n_modes:
        assert relative(np.ctypeslib.as_array(f.R, (elements, 144)), model.residual.blocks.reshape(elements, -1)) < 1e-9
    setup_library.frame_free(frame_p)
