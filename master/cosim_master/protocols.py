"""The two roles the master's parts play, as protocols: what an algorithm needs of a slave,
and what the step loop needs of an algorithm. ``fmi.fmi2_slave.FmuSlave`` is the FMU implementation;
the tests' mock slaves implement the same few methods."""
from typing import Any, Protocol, Sequence


class Slave(Protocol):
    """One simulation unit seen by the coupled system and the algorithms."""

    def refs(self, names: Sequence[str]) -> Any:
        """A handle for reading or writing the Real variables ``names`` (in that order)."""

    def set_real(self, refs: Any, values: Sequence[float], time: float = None) -> None: ...

    def get_real(self, refs: Any, time: float = None) -> Sequence[float]: ...

    def do_step(self, t: float, h: float) -> None:
        """Advance from t to t + h; raises SlaveError when the unit refuses."""

    def get_state(self) -> Any: ...

    def set_state(self, state: Any) -> None: ...

    def free_state(self, state: Any) -> None: ...


class Algorithm(Protocol):
    """A coupling scheme: ``step`` advances every slave from t (trying step h) and commits the
    coupling outputs at the end of the step it took (``StepInfo.step``, None for h)."""
    name: str
    needs_state: bool      # it rolls slaves back (get/set state)
    fixed_step: bool       # it always takes h; else StepInfo.step and next_step say what it did
    compiled_core: bool    # the compiled core (running.core) can run it; it then also says
                           # ``sequential``: later slaves take the earlier ones' outputs at t + h

    def step(self, system: Any, t: float, h: float) -> Any: ...
