"""The crane's motion drawn from a run folder: the frame (the mesh the frame FMU carries in
resources/mesh.json, bent by the recorded girder stations, exaggerated by a scale shown on the
picture), the trolley, the cable and the payload, a time stamp, and a strip of θ, φ and the
mid-girder deflection with a moving cursor; the rigid variant as a ghost where it was run.

What the drawing needs is recorded by every crane scenario: the payload's x_T, θ, φ, δ and the
frame's girder_{u,v,w}_1..5 (displacement at x = 0, L/4, L/2, 3L/4, L) and cp_v. Legs are drawn
straight from their feet to the girder's ends (their own bending is not recorded).
"""
import json
import shutil
import subprocess
import zipfile
from pathlib import Path
from typing import Callable

import numpy as np

from cosim_master import read_csv
from crane_frame.model import STATIONS

VIEWS = ("3d", "side", "top")
MAX_FRAMES = 1500          # about 0.5 GB of frames held before the GIF is written


class AnimationError(ValueError):
    """A run folder that cannot be animated; the message says why and what to do."""


def _instance(fmus: dict, model: str) -> str:
    names = [name for name, unit in fmus.items() if unit["model"] == model]
    if not names:
        raise AnimationError(f"the run has no {model} unit: only crane runs (a FlexibleFrame and a TrolleyPayload) "
                             "can be animated")
    return names[0]


class CraneRun:
    """A crane run's recorded motion: ``data`` (and ``rigid``, the rigid variant, or None),
    the frame's mesh scaled to the run's geometry, and the column names of the two units."""

    def __init__(self, folder: Path):
        folder = Path(folder)
        try:
            summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
        except (OSError, ValueError) as error:
            raise AnimationError(f"{folder}: no readable summary.json ({error}); give the folder of a run") from None
        if "fmus" not in summary:
            raise AnimationError(f"{folder}/summary.json names no FMUs: run the scenario again with this version")
        self.summary, self.folder = summary, folder
        self.frame, self.payload = _instance(summary["fmus"], "FlexibleFrame"), _instance(summary["fmus"],
                                                                                          "TrolleyPayload")
        frame_values = summary["fmus"][self.frame]["parameters"]
        self.span, self.height, self.base = frame_values["L_b"], frame_values["H_F"], frame_values["base"]
        self.l_p = summary["fmus"][self.payload]["parameters"]["l_p"]
        csv = folder / "results.csv"
        if not csv.exists():
            csv = folder / "results.incomplete.csv"
        if not csv.exists():
            raise AnimationError(f"{folder}: no results.csv")
        self.data = read_csv(csv)
        rigid = folder / "results-rigid.csv"
        self.rigid = read_csv(rigid) if rigid.exists() else None
        needed = [f"{self.payload}.{v}" for v in ("x_T", "theta", "phi", "delta")]
        missing = [n for n in needed if n not in self.data.dtype.names]
        if missing:
            raise AnimationError(f"{csv} lacks {', '.join(missing)}: add them to the scenario's [output] variables")
        self.has_stations = all(self._station(k, c) in self.data.dtype.names for k in range(STATIONS) for c in "uvw")
        self.nodes, self.elements = self._mesh(Path(summary["fmus"][self.frame]["file"]))

    def _station(self, k, component):
        return f"{self.frame}.girder_{component}_{k + 1}"

    def _mesh(self, fmu):
        """Nodes (scaled to the run's span, height and base) and element node pairs."""
        try:
            with zipfile.ZipFile(fmu) as archive:
                mesh = json.loads(archive.read("resources/mesh.json"))
        except (OSError, KeyError, ValueError, zipfile.BadZipFile) as error:
            raise AnimationError(f"{fmu}: no readable resources/mesh.json ({error}); build the FMUs again") from None
        nodes = np.array(mesh["nodes"], dtype=float)
        span, height = np.ptp(nodes[:, 0]), np.ptp(nodes[:, 1])
        base = np.ptp(nodes[:, 2]) or 1.0
        nodes = nodes * np.array([self.span / span, self.height / height, self.base / base])
        return nodes, np.array([e["nodes"] for e in mesh["elements"]])

    def stations(self, row: int) -> np.ndarray:
        """(STATIONS, 3) girder displacement at the stations in row ``row`` (zeros if not recorded)."""
        if not self.has_stations:
            return np.zeros((STATIONS, 3))
        return np.array([[self.data[self._station(k, c)][row] for c in "uvw"] for k in range(STATIONS)])

    def largest_deflection(self) -> float:
        if not self.has_stations:
            return 0.0
        return float(max(np.max(np.abs(self.data[self._station(k, c)])) for k in range(STATIONS) for c in "uvw"))


def _girder_displacement(stations, span, x):
    """Displacement (len(x), 3) along the girder: the cubic spline through the stations."""
    from scipy.interpolate import CubicSpline
    return CubicSpline(np.linspace(0.0, span, STATIONS), stations, axis=0)(np.clip(x, 0.0, span))


def frame_nodes(run: CraneRun, stations: np.ndarray, scale: float) -> np.ndarray:
    """The mesh's nodes displaced by ``scale`` × the girder's displacement; a leg node by its
    height's fraction of the girder end's."""
    nodes = run.nodes
    top = np.isclose(nodes[:, 1], run.height)
    out = nodes.copy()
    out[top] += scale * _girder_displacement(stations, run.span, nodes[top, 0])
    legs = ~top
    ends = np.where(nodes[legs, 0] < run.span / 2, 0, STATIONS - 1)
    out[legs] += scale * (nodes[legs, 1] / run.height)[:, None] * stations[ends]
    return out


def payload_line(run: CraneRun, data: np.ndarray, row: int, stations: np.ndarray, scale: float) -> np.ndarray:
    """(2, 3): the trolley (on the displaced girder) and the payload (cable l_p + δ along θ, φ)."""
    p = run.payload
    x, th, ph, de = (float(data[f"{p}.{v}"][row]) for v in ("x_T", "theta", "phi", "delta"))
    trolley = np.array([x, run.height, 0.0]) + scale * _girder_displacement(stations, run.span, np.array([x]))[0]
    e = np.array([np.sin(th) * np.cos(ph), -np.cos(th) * np.cos(ph), -np.sin(ph)])
    return np.array([trolley, trolley + (run.l_p + de) * e])


def nice_scale(largest: float, span: float) -> float:
    """A round exaggeration (1, 2 or 5 × 10^k) that draws ``largest`` at about 8 % of the span."""
    if largest <= 0:
        return 1.0
    raw = 0.08 * span / largest
    power = 10.0 ** np.floor(np.log10(raw))
    return float(max(m for m in (1, 2, 5) if m * power <= raw) * power) if raw >= 1 else 1.0


def frame_rows(times: np.ndarray, fps: float, speed: float) -> np.ndarray:
    """The rows shown: one per 1/fps s of film, i.e. speed/fps s of simulated time, and the last."""
    wanted = np.arange(times[0], times[-1], speed / fps)
    rows = np.minimum(np.searchsorted(times, wanted - 1e-12), len(times) - 1)
    return np.unique(np.append(rows, len(times) - 1))


def _project(points, view):
    """Plot coordinates of (n, 3) points: side x–y, top x–z, 3d (x, z, y) so that y is up."""
    if view == "side":
        return points[:, 0], points[:, 1]
    if view == "top":
        return points[:, 0], points[:, 2]
    return points[:, 0], points[:, 2], points[:, 1]


def animate(folder: Path | str, out: Path | str | None = None, scale: float | None = None, fps: float = 15.0,
            speed: float = 1.0, view: str = "3d", progress: Callable | None = None) -> tuple:
    """Draw the run in ``folder`` into ``out`` (default folder/animation.gif; .mp4 where ffmpeg
    is present); returns (path, frames). ``scale``: the deflection's exaggeration (default: the
    largest drawn at 8 % of the span); ``speed``: simulated seconds per second of film;
    progress(done, total) after each frame."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if view not in VIEWS:
        raise AnimationError(f"--view {view!r}: expected one of {', '.join(VIEWS)}")
    if not (fps > 0 and speed > 0) or (scale is not None and not scale > 0):
        raise AnimationError(f"--fps {fps!r}, --speed {speed!r}, --scale {scale!r}: each must be > 0")
    run = CraneRun(Path(folder))
    out = Path(out) if out is not None else run.folder / "animation.gif"
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise AnimationError(f"--out {out}: expected a .gif or .mp4 file")
    if out.suffix.lower() == ".mp4" and shutil.which("ffmpeg") is None:
        raise AnimationError(f"--out {out}: no MP4 encoder (ffmpeg) here; write a .gif instead")
    scale = scale if scale is not None else nice_scale(run.largest_deflection(), run.span)
    times = run.data["time"]
    rows = frame_rows(times, fps, speed)
    if len(rows) > MAX_FRAMES:
        faster = speed * len(rows) / MAX_FRAMES
        raise AnimationError(f"{len(rows)} frames at --fps {fps:g} and --speed {speed:g} (more than {MAX_FRAMES}): "
                             f"use --speed {faster:.2g} or a lower --fps")

    fig = plt.figure(figsize=(10, 4.6), dpi=80)
    grid = fig.add_gridspec(3, 2, width_ratios=(1.5, 1.0))
    scene = fig.add_subplot(grid[:, 0], projection="3d" if view == "3d" else None)
    strips = [fig.add_subplot(grid[i, 1]) for i in range(3)]
    p, f = run.payload, run.frame
    series = [(np.degrees(run.data[f"{p}.theta"]), "θ [°]"), (np.degrees(run.data[f"{p}.phi"]), "φ [°]")]
    cp = f"{f}.cp_v"
    series.append((1e3 * run.data[cp], "c_p,v [mm]") if cp in run.data.dtype.names else (np.zeros_like(times), "–"))
    cursors = []
    for ax, (values, label) in zip(strips, series):
        ax.plot(times, values, lw=0.9)
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        cursors.append(ax.axvline(times[0], color="C3", lw=1))
    strips[-1].set_xlabel("time [s]", fontsize=8)

    extent = np.array([[-0.15 * run.span, 1.15 * run.span], [-0.6 * run.base - 1, 0.6 * run.base + 1],
                       [0.0, 1.1 * run.height]])
    if view == "3d":
        scene.set_xlim(*extent[0]), scene.set_ylim(*extent[1]), scene.set_zlim(*extent[2])
        scene.set_box_aspect(np.ptp(extent, axis=1))
        scene.set_xlabel("x [m]", fontsize=7), scene.set_ylabel("z [m]", fontsize=7), scene.set_zlabel("y [m]",
                                                                                                       fontsize=7)
        scene.view_init(elev=18, azim=-60)
    else:
        vertical = extent[2] if view == "side" else extent[1]
        scene.set_xlim(*extent[0]), scene.set_ylim(*vertical)
        scene.set_aspect("equal")
        scene.set_xlabel("x [m]", fontsize=8), scene.set_ylabel("y [m]" if view == "side" else "z [m]", fontsize=8)
    scene.tick_params(labelsize=7)
    members = scene.plot(*([[0, 0]] * (3 if view == "3d" else 2)), color="0.25", lw=2)[0]   # one line, NaN-broken
    ghost = scene.plot(*([[0, 0]] * (3 if view == "3d" else 2)), "o--", color="C2", lw=1, ms=7, alpha=0.6,
                       label="rigid frame (ghost)")[0] if run.rigid is not None else None
    cable = scene.plot(*([[0, 0]] * (3 if view == "3d" else 2)), color="C0", lw=1.2)[0]
    trolley = scene.plot(*([[0]] * (3 if view == "3d" else 2)), "s", color="C1", ms=6)[0]
    load = scene.plot(*([[0]] * (3 if view == "3d" else 2)), "o", color="C0", ms=9)[0]
    stamp = fig.text(0.02, 0.95, "", fontsize=10)
    fig.text(0.02, 0.02, f"frame deflection × {scale:g}" + ("" if run.has_stations else " (no girder stations "
                                                                                      "recorded: girder drawn straight)"),
             fontsize=8, color="0.3")
    fig.suptitle(run.summary.get("scenario", ""), fontsize=10)
    if ghost is not None:
        scene.legend(handles=[ghost], loc="upper right", fontsize=7)

    def draw(row):
        stations = run.stations(row)
        nodes = frame_nodes(run, stations, scale)
        segments = np.full((len(run.elements), 3, 3), np.nan)
        segments[:, 0], segments[:, 1] = nodes[run.elements[:, 0]], nodes[run.elements[:, 1]]
        _set(members, _project(segments.reshape(-1, 3), view))
        points = payload_line(run, run.data, row, stations, scale)
        _set(cable, _project(points, view))
        _set(trolley, _project(points[:1], view))
        _set(load, _project(points[1:], view))
        if ghost is not None:
            rigid_row = min(int(np.searchsorted(run.rigid["time"], times[row] - 1e-12)), len(run.rigid) - 1)
            _set(ghost, _project(payload_line(run, run.rigid, rigid_row, np.zeros((STATIONS, 3)), 0.0), view))
        for cursor in cursors:
            cursor.set_xdata([times[row], times[row]])
        stamp.set_text(f"t = {times[row]:7.3f} s")

    fig.tight_layout(rect=(0, 0.04, 1, 0.93))
    moving = [members, cable, trolley, load, stamp, *cursors] + ([ghost] if ghost is not None else [])
    frames = _frames(fig, moving, rows, draw, progress)
    plt.close(fig)
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(out.stem + ".partial" + out.suffix)
    if out.suffix.lower() == ".gif":
        frames[0].save(partial, save_all=True, append_images=frames[1:], duration=round(1000 / fps), loop=0)
    else:
        _mp4(frames, fps, partial)
    partial.replace(out)
    return out, len(rows)


def _frames(fig, moving, rows, draw, progress):
    """The frames as palette images: the still parts drawn once, the moving artists over them."""
    from PIL import Image
    for artist in moving:
        artist.set_animated(True)
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    frames = []
    for i, row in enumerate(rows):
        draw(row)
        canvas.restore_region(background)
        for artist in moving:
            (artist.axes or fig).draw_artist(artist)
        rgb = np.asarray(canvas.buffer_rgba())[..., :3]
        frames.append(Image.fromarray(rgb).quantize(64, method=Image.Quantize.FASTOCTREE))
        if progress:
            progress(i + 1, len(rows))
    return frames


def _mp4(frames, fps, path):
    """Encode ``frames`` with ffmpeg (H.264, yuv420p)."""
    width, height = frames[0].size
    command = ["ffmpeg", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s",
               f"{width}x{height}", "-r", f"{fps:g}", "-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2",
               "-pix_fmt", "yuv420p", "-f", "mp4", str(path)]
    with subprocess.Popen(command, stdin=subprocess.PIPE) as encoder:
        for frame in frames:
            encoder.stdin.write(frame.convert("RGB").tobytes())
        encoder.stdin.close()
        if encoder.wait() != 0:
            raise AnimationError(f"{path}: ffmpeg failed (status {encoder.returncode})")


def _set(line, coordinates):
    if len(coordinates) == 3:
        line.set_data(coordinates[0], coordinates[1])
        line.set_3d_properties(coordinates[2])
    else:
        line.set_data(*coordinates)
