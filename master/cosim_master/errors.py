"""The master's exceptions: each carries the context a user needs to fix the cause."""


class CosimError(Exception):
    """Base of every error the master raises on purpose."""


class ScenarioError(CosimError):
    """A scenario that cannot run; ``problems`` lists every problem found, each naming the
    file, the key and the value."""

    def __init__(self, problems, source=None):
        self.problems = list(problems)
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(where + ("\n  " if len(self.problems) > 1 else "") + "\n  ".join(self.problems))

    def __reduce__(self):                # across a process pool: rebuilt from its parts, not its text
        return type(self), (self.problems, self.source)


class SlaveError(CosimError):
    """An FMU call failed; names the instance, the call, the time and the FMU's own messages."""

    def __init__(self, instance, call, time, messages=(), fatal=False):
        self.instance, self.call, self.time, self.fatal = instance, call, time, fatal
        self.messages = list(messages)
        detail = "; ".join(m for m in self.messages) or "no message from the FMU"
        kind = "fatal error" if fatal else "failed"
        when = "" if time is None else f" at t = {time:.9g} s"
        super().__init__(f"{instance}: {call} {kind}{when}: {detail}")

    def __reduce__(self):
        return type(self), (self.instance, self.call, self.time, self.messages, self.fatal)


class Interrupted(CosimError):
    """The run was interrupted by the user (Ctrl-C) between two steps."""
