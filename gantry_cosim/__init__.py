"""gantry-cosim, the application: the command line (``cli``), the FMU builders (``fmu_builder``
for the pythonfmu FMUs, ``native_builder`` for the self-contained C ones), the crane's in-process
coupling (``crane``) and the monolithic reference (``monolithic``), the step-size study with
its references (``step_study``, ``references``), the paper's figures (``paper``), the benchmark
(``bench``) and a plain C FMI host for tests (``fmi_host``). The generic master is
``cosim_master``; the physics is in the FMUs' packages (crane_frame, crane_payload, ...)."""
