"""The speed-up machinery of the slaves, apart from FMI's semantics (``semantics``): values
read and written through plans prepared once per list of value references (an ``itemgetter``,
a slice), outputs computed at their first read after a step (never in doStep; the on-demand
group only when one of it is read), and the complete FMU state as a picklable copy."""
import math
import pickle
import traceback
from operator import itemgetter
from typing import Sequence


def _as_slice(indices):
    """A slice for consecutive ``indices`` (a list), else the list."""
    if indices and indices == list(range(indices[0], indices[0] + len(indices))):
        return slice(indices[0], indices[0] + len(indices))
    return indices


class FastAccess:
    """Mixed into ModelSlave: the hot path of get_real/set_real and the FMU state. It uses the
    slave's ``flat`` values, ``_references``, ``_reals`` (value reference → (name, role) of
    every Real), OUTPUTS, ON_DEMAND, ``outputs``/``outputs_on_demand``, and falls back to the
    slave's checked ``_get_checked``/``_set_checked`` for anything its plans do not cover."""

    def _plan_access(self):
        eager = [self._references[v.name] for v in self.OUTPUTS if v.name not in self.ON_DEMAND]
        demand = [self._references[v.name] for v in self.OUTPUTS if v.name in self.ON_DEMAND]
        self._eager, self._demand = _as_slice(eager), _as_slice(demand)
        self._eager_set, self._demand_set = frozenset(eager), frozenset(demand)
        self._stale = self._stale_demand = False   # outputs not yet computed for the current state
        self._reads, self._writes = {}, {}          # value references asked for → prepared access

    def _refresh(self, vrs=None):
        """Compute the stale outputs (those among ``vrs`` only, when given) for the current state.
        A failure is logged and leaves NaN: no FMI call raises."""
        if self._initial_from is None:      # no model yet (its set-up failed): nothing to show
            return
        groups = ((self._eager, self._eager_set, "_stale", self.outputs),
                  (self._demand, self._demand_set, "_stale_demand", self.outputs_on_demand))
        for where, members, flag, compute in groups:
            if not getattr(self, flag) or (vrs is not None and members.isdisjoint(vrs)):
                continue
            setattr(self, flag, False)
            try:
                values = list(compute())
                if len(values) != len(members):
                    raise ValueError(f"{compute.__name__}() gave {len(values)} values for {len(members)} outputs")
            except Exception:
                self._misuse(f"computing the outputs failed at t = {self._time:.9g} s\n" + traceback.format_exc())
                values = [math.nan] * len(members)
            if isinstance(where, slice):
                self.flat[where] = values
            else:
                for vr, value in zip(where, values):
                    self.flat[vr] = value

    def _read_plan(self, key):
        """(getter of the values of ``key`` from ``flat``, whether it reads outputs), or None when
        a value reference in it is not a Real (the slow path logs it)."""
        if any(vr not in self._reals for vr in key):
            return None
        pick = itemgetter(*key)
        getter = (lambda flat: [pick(flat)]) if len(key) == 1 else (lambda flat: list(pick(flat)))
        return getter, not (self._eager_set.isdisjoint(key) and self._demand_set.isdisjoint(key))

    def get_real(self, vrs: Sequence[int]) -> list:
        if self._phase in ("instantiated", "initialization"):
            try:
                self._prepare()
            except ValueError:      # logged; exiting initialisation refuses the steps
                pass
        key = tuple(vrs)
        plan = self._reads.get(key)
        if plan is None:
            plan = self._reads[key] = self._read_plan(key) or (None, True)
        getter, outputs = plan
        if outputs and (self._stale or self._stale_demand):
            self._refresh(key)
        if getter is None:
            return self._get_checked(key)
        return getter(self.flat)

    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        key = tuple(vrs)
        plan = self._writes.get(key)
        if plan is None:
            simple = all(self._reals.get(vr, ("", ""))[1] == "input" for vr in key)
            plan = self._writes[key] = _as_slice(list(key)) if simple else False
        if plan is False:
            self._set_checked(vrs, values)
        elif isinstance(plan, slice):
            self.flat[plan] = values
        else:
            flat = self.flat
            for vr, value in zip(plan, values):
                flat[vr] = value

    def _get_fmu_state(self):
        return {"flat": list(self.flat), "stale": (self._stale, self._stale_demand), "initialized": self._initialized,
                "phase": self._phase, "time": self._time, "failed": self._failed,
                "built_from": self._built_from, "initial_from": self._initial_from,
                "model": self.model_state() if self.model is not None else None}

    def _set_fmu_state(self, state):
        self.flat[:] = state["flat"]
        self._stale, self._stale_demand = state["stale"]
        if state["built_from"] is not None and self._built_from != state["built_from"]:
            self.build()
        self._built_from, self._initial_from = state["built_from"], state["initial_from"]
        if state["model"] is not None:
            self.restore_model_state(pickle.loads(pickle.dumps(state["model"])))
        self._initialized = state["initialized"]
        self._phase, self._time, self._failed = state["phase"], state["time"], state["failed"]

    @staticmethod
    def _fmu_state_to_bytes(state):
        return pickle.dumps(state)

    @staticmethod
    def _fmu_state_from_bytes(data):
        return pickle.loads(data)
