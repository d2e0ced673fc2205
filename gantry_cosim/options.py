"""What the commands share: the repository's folders, the progress bar and message line, --set
overrides, worker counts, study report folders and the one-line error report."""
import argparse
import sys
import time
from pathlib import Path

from cosim_master import CosimError, output_folder


REPOSITORY = Path(__file__).resolve().parent.parent
SCENARIOS = REPOSITORY / "scenarios"


class Progress:
    """A one-line progress bar on stderr (a line per 10 % when not a terminal)."""

    def __init__(self, stream=sys.stderr):
        self.stream = stream
        self.tty = stream.isatty()
        self.last = -1
        self.started = time.perf_counter()

    def __call__(self, run, fraction, t):
        if self.tty:
            bar = "#" * int(30 * fraction)
            self.stream.write(f"\r  {run:<10} [{bar:<30}] {100 * fraction:5.1f} %  t = {t:8.3f} s")
            if fraction >= 1:
                self.stream.write("\n")
            self.stream.flush()
        elif int(10 * fraction) != self.last:
            self.last = int(10 * fraction)
            self.stream.write(f"  {run}: {100 * fraction:.0f} % (t = {t:.3f} s)\n")


def log_message(instance: str, status: str, message: str) -> None:
    """An FMU's message above warning, on its own line of stderr."""
    if status in ("discard", "error", "fatal"):
        sys.stderr.write(f"\n  {instance} [{status}] {message}\n")


def parse_value(text: str) -> object:
    """A --set value: a number, true/false, else the string itself."""
    lowered = text.strip().lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def parse_settings(items: list | None) -> dict:
    """{"instance.variable": value} of the --set items; SystemExit naming a malformed one."""
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"--set {item!r}: expected instance.variable=value")
        out[key.strip()] = parse_value(value)
    return out


def processes_ok(args: argparse.Namespace) -> bool:
    """False, after saying so, when --processes asks for fewer than one."""
    if args.processes < 1:
        print(f"error: --processes {args.processes}: give at least 1", file=sys.stderr)
        return False
    return True


def study_folder(args: argparse.Namespace, kind: str, source: Path | str | None = None) -> Path | None:
    """A study's locked report folder once --processes is checked (``report_folder``), or None
    after printing why not."""
    return report_folder(args, kind, source) if processes_ok(args) else None


def report_folder(args: argparse.Namespace, kind: str, source: Path | str | None = None) -> Path:
    """The locked report folder of a study command (``--out``, else results/KIND/STEM), or
    None after printing why it cannot be used."""
    try:
        return output_folder(Path(source or args.scenario).stem, args.out, overwrite=args.overwrite,
                             root=Path("results") / kind)
    except CosimError as error:
        print(f"error: {error}", file=sys.stderr)
        return None


def report(error: Exception) -> None:
    """Print a master error for the user, with this project's hint where an FMU is missing
    from the build folder (the master itself knows no build tool)."""
    text = str(error)
    if "no such file" in text and "/build/fmus/" in text:
        text += "\n  (build the FMUs with: gantry-cosim build-fmus)"
    print(f"error: {text}", file=sys.stderr)
