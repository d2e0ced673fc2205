"""Frame meshes: nodes, elements, sections, supports; the default gantry of docs/model.md §2."""
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np


@dataclass(frozen=True)
class Section:
    """Beam section and material (SI). Iz: bending in the local x–y plane, Iy: x–z plane."""
    A: float
    Iy: float
    Iz: float
    J: float
    E: float = 2.1e11
    G: float = 2.1e11 / 2.6
    rho: float = 7860.0

    def check(self, name: str) -> list:
        """Problems of a non-physical section, as messages naming the value."""
        return [f"{name}.{key} = {getattr(self, key)!r} must be > 0"
                for key in ("A", "Iy", "Iz", "J", "E", "G", "rho")
                if not getattr(self, key) > 0 or not np.isfinite(getattr(self, key))]


@dataclass
class Mesh:
    """A space-frame mesh. Node ids are row indices of ``nodes``.

    nodes (n, 3) [m]; elements (e, 2) node ids; vecxz (e, 3); section (e,) names;
    fixed (n, 6) bool, True = DOF fixed (u, v, w, θx, θy, θz);
    girder_nodes: node ids along the girder from x = 0 to x = L_b; midpoint_node.
    """
    nodes: np.ndarray
    elements: np.ndarray
    vecxz: np.ndarray
    section: list
    sections: dict
    fixed: np.ndarray
    girder_nodes: list
    midpoint_node: int = -1
    girder_elements: list = field(default_factory=list)

    def __post_init__(self):
        self.nodes = np.asarray(self.nodes, float)
        self.elements = np.asarray(self.elements, int).reshape(-1, 2)
        self.vecxz = np.asarray(self.vecxz, float).reshape(-1, 3)
        self.fixed = np.asarray(self.fixed, bool).reshape(-1, 6)

    @property
    def n_dof(self) -> int:
        return 6 * len(self.nodes)

    def element_dofs(self) -> np.ndarray:
        """Global DOF indices (e, 12) of every element."""
        base = 6 * self.elements
        return np.concatenate([base[:, :1] + np.arange(6), base[:, 1:] + np.arange(6)], axis=1)

    def to_json(self, frequencies_hz: Sequence[float] = ()) -> dict:
        """The exchange format of ``gantry-cosim frame-info --json`` (OpenSees conventions)."""
        sections = {name: {"A": s.A, "Iy": s.Iy, "Iz": s.Iz, "J": s.J, "E": s.E, "G": s.G,
                           "rho": s.rho, "torsional_mass": "rho*(Iy+Iz)"}
                    for name, s in self.sections.items()}
        return {
            "nodes": self.nodes.tolist(),
            "elements": [{"nodes": [int(i), int(j)], "section": s, "vecxz": v.tolist()}
                         for (i, j), s, v in zip(self.elements, self.section, self.vecxz)],
            "sections": sections,
            "supports": [{"node": int(i), "dofs": [bool(b) for b in self.fixed[i]]}
                         for i in np.flatnonzero(self.fixed.any(axis=1))],
            "girder_nodes": [int(i) for i in self.girder_nodes],
            "midpoint_node": int(self.midpoint_node),
            "frequencies_hz": [float(f) for f in frequencies_hz],
        }


@dataclass(frozen=True)
class GantryGeometry:
    """Default gantry (docs/model.md §2): girder (0, H_F, 0)–(L_b, H_F, 0), an A-frame of two legs
    at each end with feet at (x_end, 0, ±base/2); feet pinned unless ``clamped_feet``."""
    span: float = 12.0
    height: float = 10.6
    base: float = 6.0
    n_girder: int = 24
    n_leg: int = 8
    girder: Section = Section(A=1.51e-2, Iy=8.563e-5, Iz=2.517e-4, J=1.85e-6)   # HEB 300
    leg: Section = Section(A=3.45e-2, Iy=1.915e-4, Iz=1.619e-3, J=1.539e-5)     # HEM 500
    clamped_feet: bool = False

    def check(self) -> list:
        """Every problem of the geometry, as messages naming the value."""
        problems = []
        for key in ("span", "height", "base"):
            value = getattr(self, key)
            if not value > 0 or not np.isfinite(value):
                problems.append(f"{key} = {value!r} must be > 0")
        for key in ("n_girder", "n_leg"):
            value = getattr(self, key)
            if int(value) != value or value < 1:
                problems.append(f"{key} = {value!r} must be an integer ≥ 1")
        return problems + self.girder.check("girder") + self.leg.check("leg")

    def mesh(self) -> Mesh:
        problems = self.check()
        if problems:
            raise ValueError("; ".join(problems))
        ng, nl = int(self.n_girder), int(self.n_leg)
        xs = np.linspace(0.0, self.span, ng + 1)
        nodes = [[x, self.height, 0.0] for x in xs]
        elements = [[i, i + 1] for i in range(ng)]
        vecxz = [[0.0, 0.0, 1.0]] * ng
        section = ["girder"] * ng
        fixed = [[False] * 6 for _ in nodes]
        foot_dofs = [True] * 6 if self.clamped_feet else [True, True, True, False, False, False]
        for top in (0, ng):
            x = xs[top]
            for side in (-1.0, 1.0):
                foot = np.array([x, 0.0, side * self.base / 2])
                start = np.array(nodes[top])
                previous = top
                axis = (foot - start) / np.linalg.norm(foot - start)
                # local z ⟂ leg in the A-frame plane, so local y = ±x̂: Iz resists sway along x
                leg_vecxz = np.cross(axis, [1.0, 0.0, 0.0])
                for k in range(1, nl + 1):
                    nodes.append((start + (foot - start) * k / nl).tolist())
                    fixed.append(foot_dofs if k == nl else [False] * 6)
                    elements.append([previous, len(nodes) - 1])
                    vecxz.append(leg_vecxz.tolist())
                    section.append("leg")
                    previous = len(nodes) - 1
        return Mesh(nodes=nodes, elements=elements, vecxz=vecxz, section=section,
                    sections={"girder": self.girder, "leg": self.leg}, fixed=fixed,
                    girder_nodes=list(range(ng + 1)),
                    midpoint_node=ng // 2 if ng % 2 == 0 else -1,
                    girder_elements=list(range(ng)))


def beam_mesh(length: float, n: int, section: Section, supports: str = "simply-supported",
              planar: bool = False) -> Mesh:
    """A straight beam along +x from the origin (vecxz = ẑ, local axes = global axes).

    supports: "cantilever" (x = 0 clamped) or "simply-supported" (translations fixed at both
    ends, torsion and axial motion held at x = 0). planar keeps only v and θz (x–y bending).
    """
    nodes = np.column_stack([np.linspace(0.0, length, n + 1), np.zeros(n + 1), np.zeros(n + 1)])
    fixed = np.zeros((n + 1, 6), bool)
    if supports == "cantilever":
        fixed[0] = True
    elif supports == "simply-supported":
        fixed[0, :4] = True
        fixed[n, 1:3] = True
    else:
        raise ValueError(f"supports = {supports!r}: use 'cantilever' or 'simply-supported'")
    if planar:
        fixed[:, [0, 2, 3, 4]] = True
    return Mesh(nodes=nodes, elements=np.column_stack([np.arange(n), np.arange(1, n + 1)]),
                vecxz=np.tile([0.0, 0.0, 1.0], (n, 1)), section=["beam"] * n,
                sections={"beam": section}, fixed=fixed, girder_nodes=list(range(n + 1)),
                midpoint_node=n // 2 if n % 2 == 0 else -1, girder_elements=list(range(n)))
