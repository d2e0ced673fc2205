"""Ctrl-C and SIGTERM as a flag checked where stopping is safe (between steps, never inside an FMU
call; after a run's results are written), and SIGTERM made what Ctrl-C is."""
import signal

from cosim_master.errors import Interrupted


def raise_interrupt(signum: int, frame: object) -> None:
    """A signal handler that makes SIGTERM what Ctrl-C is: a KeyboardInterrupt."""
    raise KeyboardInterrupt


class InterruptFlag:
    """Turns Ctrl-C (and SIGTERM, unless the process handles it otherwise) into a flag, for the
    block it is entered for; a second one raises KeyboardInterrupt at once."""

    def __init__(self):
        self.raised = False
        self._previous = self._previous_term = None

    def __enter__(self):
        try:
            self._previous = signal.signal(signal.SIGINT, self._handler)
        except ValueError:        # not the main thread: no handler, Ctrl-C behaves as usual
            self._previous = None
            return self
        if signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, raise_interrupt):
            self._previous_term = signal.signal(signal.SIGTERM, self._handler)    # SIGTERM as Ctrl-C
        return self

    def _handler(self, signum, frame):
        if self.raised:                       # a second Ctrl-C: the user insists
            raise KeyboardInterrupt
        self.raised = True

    def __exit__(self, *exc):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        if self._previous_term is not None:
            signal.signal(signal.SIGTERM, self._previous_term)
            self._previous_term = None

    def check(self, when: str) -> None:
        """Raise Interrupted (saying ``when``) if Ctrl-C was pressed."""
        if self.raised:
            raise Interrupted(f"interrupted by the user {when}")
