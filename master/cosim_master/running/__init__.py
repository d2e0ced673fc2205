"""Running a scenario: the coupled system, the algorithms and their registry, opening and
initialising the FMUs, the step loop and its compiled core, one run (``execution.run``)."""
