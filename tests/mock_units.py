"""Mock slaves for algorithm tests: linear units stepped exactly (matrix exponential) with
their inputs held, so the only error left is the coupling's."""
import numpy as np
from scipy.linalg import expm

from cosim_master.scenario.model import Connection


class LinearUnit:
    """ẋ = A x + B u, y = C x + D u, advanced exactly over each step with u held."""
    can_get_state = True

    def __init__(self, A, B, C, D, x0, inputs, outputs):
        self.A, self.B, self.C, self.D = (np.atleast_2d(np.asarray(m, float)) for m in (A, B, C, D))
        self.x = np.asarray(x0, float)
        self.names = list(inputs) + list(outputs)
        self.n_in = len(inputs)
        self.u = np.zeros(self.n_in)
        self.steps = 0
        self._cache = {}

    def refs(self, names):
        return [self.names.index(n) for n in names]

    def set_real(self, refs, values, t=None):
        for r, v in zip(refs, values):
            self.u[r] = v

    def get_real(self, refs, t=None):
        y = self.C @ self.x + self.D @ self.u
        return [float(self.u[r]) if r < self.n_in else float(y[r - self.n_in]) for r in refs]

    def do_step(self, t, h):
        if h not in self._cache:
            n, m = self.A.shape[0], self.B.shape[1]
            big = np.zeros((n + m, n + m))
            big[:n, :n], big[:n, n:] = self.A, self.B
            e = expm(big * h)
            self._cache[h] = (e[:n, :n], e[:n, n:])
        phi, gamma = self._cache[h]
        self.x = phi @ self.x + gamma @ self.u
        self.steps += 1

    def get_state(self):
        return (self.x.copy(), self.u.copy())

    def set_state(self, state):
        self.x, self.u = state[0].copy(), state[1].copy()

    def free_state(self, state):
        pass


def two_mass_oscillator(m1=1.0, k1=10.0, m2=1.0, k2=1000.0, kc=100.0, dc=1.0):
    """Two-mass oscillator, displacement–displacement coupling: each unit integrates its mass
    on its spring and the coupling spring–damper kc, dc to the other mass, whose position and
    velocity it receives (no output has direct feedthrough).
    Returns (units, connections, monolithic A, x0 of [x1, v1, x2, v2])."""
    def unit(m, k, x0, own, other):
        return LinearUnit(A=[[0, 1], [-(k + kc) / m, -dc / m]], B=[[0, 0], [kc / m, dc / m]], C=np.eye(2),
                          D=np.zeros((2, 2)), x0=x0, inputs=[f"x{other}", f"v{other}"],
                          outputs=[f"x{own}", f"v{own}"])
    units = {"a": unit(m1, k1, [1.0, 0.0], 1, 2), "b": unit(m2, k2, [0.0, 0.0], 2, 1)}
    connections = [Connection(("a", "x1"), ("b", "x1")), Connection(("a", "v1"), ("b", "v1")),
                   Connection(("b", "x2"), ("a", "x2")), Connection(("b", "v2"), ("a", "v2"))]
    A = np.array([[0, 1, 0, 0], [-(k1 + kc) / m1, -dc / m1, kc / m1, dc / m1],
                  [0, 0, 0, 1], [kc / m2, dc / m2, -(k2 + kc) / m2, -dc / m2]])
    return units, connections, A, np.array([1.0, 0.0, 0.0, 0.0])
