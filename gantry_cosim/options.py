"""Command-line values shared by the commands: --set overrides and study report folders."""
import argparse
import sys
from pathlib import Path

from cosim_master import CosimError, output_folder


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
