"""gantry-cosim, the application: the command line (``cli``), the FMU builders (``fmu_builder``
for the pythonfmu FMUs, ``native_builder`` for the self-contained C ones), the crane's in-process
coupling (``crane``) and the monolithic reference (``monolithic``), the step-size study with
its references (``step_study``, ``references``), the paper's figures (``paper``), the benchmark
(``bench``) and a plain C FMI host for tests (``fmi_host``). The generic master is
``cosim_master``; the physics is in the FMUs' packages (crane_frame, crane_payload, ...)."""
from cosim_master import moved

# the previous release's module paths, importable for one more (cosim_master.moved)
moved.install({"gantry_cosim.fmus": ("gantry_cosim.fmu_builder",), "gantry_cosim.native": ("gantry_cosim.native_builder",),
               "gantry_cosim.validate": ("gantry_cosim.step_study",), "gantry_cosim.direct": ("gantry_cosim.crane",)})
