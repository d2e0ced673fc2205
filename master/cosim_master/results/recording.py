"""Recording a run: one row per committed communication point (time first, then the recorded
variables), handed to sinks.

- ``Table``: every row in memory (studies, tests);
- ``CsvStream``: rows appended to a CSV file, flushed and synced at least once per second of
  wall time, so a killed run keeps what it computed;
- ``Thinned``: a copy of bounded size (every k-th row, k doubling as the run grows) for plots
  of a run whose full rows are on disk, so memory does not grow with the run's length.
"""
import errno
import itertools
import os
import resource
import shutil
import time
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from cosim_master.errors import CosimError


class Table:
    """Every row, in blocks of ``block`` rows."""

    def __init__(self, width: int, block: int = 4096):
        self.width, self.block = width, block
        self.blocks, self.count = [], 0

    def add(self, row: np.ndarray) -> None:
        if self.count == len(self.blocks) * self.block:
            self.blocks.append(np.empty((self.block, self.width)))
        self.blocks[-1][self.count % self.block] = row
        self.count += 1

    def add_rows(self, rows: np.ndarray) -> None:
        i = 0
        while i < len(rows):
            if self.count == len(self.blocks) * self.block:
                self.blocks.append(np.empty((self.block, self.width)))
            at = self.count % self.block
            take = min(self.block - at, len(rows) - i)
            self.blocks[-1][at:at + take] = rows[i:i + take]
            self.count += take
            i += take

    def rows(self) -> np.ndarray:
        if not self.blocks:
            return np.zeros((0, self.width))
        return np.concatenate(self.blocks)[:self.count]


class Thinned:
    """At most ``capacity`` rows: every ``stride``-th row plus the latest one."""

    def __init__(self, width: int, capacity: int = 1 << 15):
        self.kept = np.full((capacity, width), np.nan)      # touched now: memory does not grow later
        self.count = 0          # rows kept
        self.seen = 0           # rows offered
        self.stride = 1
        self.latest = None

    def add(self, row: np.ndarray) -> None:
        if self.seen % self.stride == 0:
            if self.count == len(self.kept):
                half = self.kept[::2].copy()
                self.kept[:len(half)] = half
                self.count, self.stride = len(half), 2 * self.stride
            if self.seen % self.stride == 0:
                self.kept[self.count] = row
                self.count += 1
        self.latest = row.copy()
        self.seen += 1

    def add_rows(self, rows: np.ndarray) -> None:
        """``add`` for each row, touching only the rows it keeps."""
        i, n = 0, len(rows)
        while i < n:
            skip = (-self.seen) % self.stride
            if i + skip >= n:
                self.seen += n - i
                break
            i += skip
            self.seen += skip
            self.add(rows[i])
            i += 1
        if n:
            self.latest = rows[-1].copy()

    def rows(self) -> np.ndarray:
        kept = self.kept[:self.count]
        if self.latest is not None and (self.count == 0 or kept[-1, 0] != self.latest[0]):
            kept = np.vstack([kept, self.latest])
        return kept


def header(names: list, units: dict) -> str:
    """The CSV header: 'name [unit]' per column (no brackets without a unit)."""
    return ",".join(f"{n} [{units[n]}]" if units.get(n) else n for n in names)


class CsvStream:
    """Rows appended to ``path`` as CSV (17 significant digits); written and synced when
    ``interval`` seconds of wall time have passed since the last write, and on close. A write
    that fails (disk full, the file-size limit) is cut back to the last whole row, so every line
    on disk is complete, and raises a CosimError naming the file and the space or limit."""

    def __init__(self, path: Path, names: list, units: dict, interval: float = 1.0):
        self.path, self.interval = Path(path), interval
        self.format = ",".join(["%.17g"] * len(names)) + "\n"
        self.pending = [header(names, units) + "\n"]
        self.written = 0                     # bytes on disk, every one of them in whole rows
        self.fd = None
        try:
            self.fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        except OSError as error:
            raise CosimError(f"cannot write results to {self.path}: {error.strerror}") from None
        self.flushed = time.monotonic()
        self.flush()

    def add(self, row: np.ndarray) -> None:
        self.pending.append(self.format % tuple(row.tolist()))
        self._flush_when_due()

    def add_rows(self, rows: np.ndarray) -> None:
        form = self.format
        self.pending += [form % tuple(row) for row in rows.tolist()]
        self._flush_when_due()

    def _flush_when_due(self):
        if time.monotonic() - self.flushed >= self.interval or len(self.pending) >= 4096:
            self.flush()

    def flush(self) -> None:
        if self.fd is None:
            return
        data = "".join(self.pending).encode("utf-8")
        done = 0
        try:
            while done < len(data):
                done += os.write(self.fd, memoryview(data)[done:])
            os.fsync(self.fd)
        except OSError as error:
            self._fail(error, self.written + data.rfind(b"\n", 0, done) + 1)
        self.written += len(data)
        self.pending.clear()
        self.flushed = time.monotonic()

    def _fail(self, error, whole):
        """Cut the file back to its ``whole`` bytes of whole rows, close it, raise the reason."""
        try:
            os.ftruncate(self.fd, whole)
            os.fsync(self.fd)
        except OSError:
            pass
        os.close(self.fd)
        self.fd = None
        raise CosimError(f"writing results to {self.path} failed: {space_problem(self.path, error)}; the rows "
                         "written so far are complete") from None

    def close(self) -> None:
        if self.fd is not None:
            try:
                self.flush()
            finally:
                if self.fd is not None:
                    os.close(self.fd)
                    self.fd = None


def space_problem(path: Path, error: OSError) -> str:
    """Why a write to ``path`` failed, with the free space or the file-size limit it met."""
    if error.errno == errno.ENOSPC:
        try:
            free = shutil.disk_usage(Path(path).parent).free
        except OSError:
            free = 0
        return f"no space left on its file system ({free} bytes free)"
    if error.errno == errno.EFBIG:
        limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        return f"file too large for the process's file-size limit ({limit} bytes, ulimit -f)"
    return error.strerror or str(error)


class Recorder:
    """Reads the recorded variables at each communication point and passes the row to the
    sinks; ``read(t)`` returns the variables' values."""

    def __init__(self, names: list, read, sinks: list):
        self.names = list(names)
        self.read = read
        self.sinks = sinks
        self.count = 0
        self._row = np.empty(len(self.names) + 1)

    def record_rows(self, rows: np.ndarray) -> None:
        """Rows made elsewhere (the compiled core): time first, then the recorded variables."""
        for sink in self.sinks:
            sink.add_rows(rows)
        self.count += len(rows)

    def record(self, t: float) -> None:
        row = self._row
        row[0] = t
        row[1:] = self.read(t)
        for sink in self.sinks:                  # each sink copies what it keeps
            sink.add(row)
        self.count += 1

    def result(self) -> np.ndarray:
        """The rows of the first sink as a record array."""
        return structured(self.sinks[0].rows(), self.names)

    def close(self) -> None:
        """Close the sinks that hold files (each is tried; the first failure is raised)."""
        errors = []
        for sink in self.sinks:
            if hasattr(sink, "close"):
                try:
                    sink.close()
                except CosimError as error:
                    errors.append(error)
        if errors:
            raise errors[0]


def memory_recorder(names: list, read: Callable) -> "Recorder":
    """A Recorder keeping every row in memory; ``result()`` gives them."""
    return Recorder(names, read, [Table(len(names) + 1)])


def structured(rows: np.ndarray, names: list) -> np.ndarray:
    """A record array with a ``time`` column and one per name, from rows [time, values...]."""
    dtype = [("time", float)] + [(n, float) for n in names]
    if not len(rows):
        return np.zeros(0, dtype)
    return np.rec.fromarrays(np.asarray(rows).T.copy(), dtype=dtype)


def read_chunks(path: Path, rows: int = 8192) -> Iterator[np.ndarray]:
    """Yield a CSV written by this module in record-array chunks of ``rows`` rows (units
    dropped from the names), so a long run is processed in bounded memory."""
    with open(path, encoding="utf-8") as f:
        names = [h.split(" [")[0] for h in f.readline().strip().split(",")]
        while True:
            lines = list(itertools.islice(f, rows))
            if not lines:
                return
            values = np.loadtxt(lines, delimiter=",", ndmin=2)
            yield np.rec.fromarrays(values.T, names=names)
