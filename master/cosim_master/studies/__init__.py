"""Studies over many runs: step-size validation and its report, long-run stability, parameter
sweeps, and the process pools (or Dask) that run their jobs."""
