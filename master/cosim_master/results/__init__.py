"""What runs leave: ``RunResult``, the recorder and its sinks, result folders with CSV, derived
columns, metrics and summary, plots, and the error estimate from a run at h/2."""
