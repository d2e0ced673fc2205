"""What runs leave: ``RunResult``, the recorder and its sinks, result folders with CSV, derived
columns, metrics and summary, plots, report.html, and the error estimate from a run at h/2."""
from cosim_master.results.folder import (ResultFolder, atomic_write, begin_results, chunks, csv_name, metric_value,
                                         output_folder, read_csv, strict_json, write_derived, write_results)
from cosim_master.results.run_result import RunResult, variable_units

__all__ = ["ResultFolder", "RunResult", "atomic_write", "begin_results", "chunks", "csv_name", "metric_value",
           "output_folder", "read_csv", "strict_json", "variable_units", "write_derived", "write_results"]
