"""PNG plots of one simulation run, in the style of the paper's Figs. 5-12.

plot_run(run_dir) reads the files that the simulator writes into run_dir:

  * trajectory.csv  t, q1..qN, qd1..qdN, tau1..tauN, xe_x, xe_y, xe_phi, then
                    xv{j}_x, xv{j}_y, xv{j}_phi for each virtual end-point j (SI units).
  * target.csv      t, then d{p}_{a} and tgt_{p}_{a} for each controlled point p and task axis a.
  * summary.json    scenario, law, title, num_joints, link_lengths_m, points, optional center.

and writes into run_dir:

  * stick.png          (a) stick pictures with the end-effector and virtual end-point paths,
                       and the desired circle when summary.json has a centre;
  * displacements.png  (b), (c) measured deviation (solid) and target response (dashed),
                       one column per controlled point, one row per task axis.
"""
from __future__ import annotations

import csv
import json
import textwrap
from pathlib import Path

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (must follow matplotlib.use)

TRAJECTORY_FILE = "trajectory.csv"
TARGET_FILE = "target.csv"
SUMMARY_FILE = "summary.json"
STICK_PNG = "stick.png"
DISPLACEMENTS_PNG = "displacements.png"

STICK_INTERVAL_S = 0.1  # time between stick pictures, as in the paper's figures [s]
MAX_STICK_FRAMES = 25  # more frames than this turn the picture into a grey blur
DPI = 120
STICK_FIG_IN = (6.0, 6.0)  # stick picture size [inch]
PANEL_FIG_IN = (3.4, 2.0)  # size of one displacement panel (width, height) [inch]
LINE_W = 0.8  # thin lines, as printed in the paper
GREY = "0.7"  # intermediate stick pictures
GREY_TEXT = "0.4"  # notes inside panels
JOINT_MARKER_SIZE = 3.0  # [pt]
PATH_MARKER_SIZE = 4.0  # virtual end-point marks [pt]
M_TO_MM = 1000.0
CIRCLE_SEGMENTS = 360  # polygon used for the desired circle
TIME_EPS_S = 1e-9  # tolerance when matching picture times to rows [s]
TITLE_WRAP_CHARS = 60  # characters per title line
SUPTITLE_IN = 0.8  # extra figure height for the two-line title [inch]

# How each task axis is shown: (scale from SI units, axis label).
AXIS_DISPLAY = {
    "x": (M_TO_MM, "x [mm]"),
    "y": (M_TO_MM, "y [mm]"),
    "r": (M_TO_MM, "r [mm]"),
    "phi": (1.0, "\u03c6 [rad]"),
}


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    """Read a headed numeric CSV into {column name: float array}; empty cells become NaN."""
    if not path.is_file():
        raise FileNotFoundError(f"missing run file: {path}")
    with path.open(newline="") as f:
        header = [h.strip() for h in next(csv.reader(f), [])]
    if not header:
        raise ValueError(f"{path}: no header row")
    data = np.genfromtxt(path, delimiter=",", skip_header=1, dtype=float,
                         missing_values="", filling_values=np.nan)
    data = np.atleast_2d(data) if data.size else np.empty((0, len(header)))
    if data.shape[0] == 0:
        raise ValueError(f"{path}: no data rows")
    if data.shape[1] != len(header):
        raise ValueError(f"{path}: {data.shape[1]} values per row but {len(header)} column names")
    return {name: data[:, i] for i, name in enumerate(header)}


def _read_summary(path: Path) -> dict:
    """summary.json as a dict."""
    if not path.is_file():
        raise FileNotFoundError(f"missing run file: {path}")
    return json.loads(path.read_text())


def _figure_title(summary: dict, what: str) -> str:
    """'fig7 (second): <title>' plus the name of the panel."""
    head = f"{summary.get('scenario', '?')} ({summary.get('law', '?')})"
    title = summary.get("title")
    # Titles are wrapped so that a long scenario title stays inside a one-column figure.
    text = textwrap.fill(f"{head}: {title}", TITLE_WRAP_CHARS) if title else head
    return f"{text}\n{what}"


def joint_positions(q: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Base, joint and tip positions for joint angles q of shape (rows, N).

    Returns x, y of shape (rows, N + 1): column 0 is joint 1 at the origin, column k is
    p_k = p_{k-1} + L_k (cos phi_k, sin phi_k) with phi_k = q_1 + ... + q_k, the last is the tip.
    """
    phi = np.cumsum(q, axis=1)
    zeros = np.zeros((q.shape[0], 1))
    x = np.hstack([zeros, np.cumsum(lengths * np.cos(phi), axis=1)])
    y = np.hstack([zeros, np.cumsum(lengths * np.sin(phi), axis=1)])
    return x, y


def _stick_rows(t: np.ndarray) -> tuple[np.ndarray, float]:
    """Row indices of the stick pictures and the time between them [s].

    Pictures are drawn every STICK_INTERVAL_S from the first row, plus the last row; for long
    runs the interval is the smallest multiple of STICK_INTERVAL_S that keeps the count at
    MAX_STICK_FRAMES or below.
    """
    span = float(t[-1] - t[0])
    steps = max(1, int(np.ceil(span / (STICK_INTERVAL_S * (MAX_STICK_FRAMES - 1)) - TIME_EPS_S)))
    interval = STICK_INTERVAL_S * steps
    times = t[0] + np.arange(0.0, span + TIME_EPS_S, interval)
    rows = np.searchsorted(t, times - TIME_EPS_S).clip(0, len(t) - 1)
    return np.unique(np.append(rows, len(t) - 1)), interval


def _virtual_point_names(traj: dict[str, np.ndarray]) -> list[str]:
    """xv1, xv2, ... for which trajectory.csv has x and y columns (stops at the first gap)."""
    names, j = [], 1
    while f"xv{j}_x" in traj and f"xv{j}_y" in traj:
        names.append(f"xv{j}")
        j += 1
    return names


def plot_stick(traj: dict[str, np.ndarray], summary: dict, out: Path) -> Path:
    """Stick pictures of the arm with the end-effector and virtual end-point paths."""
    n = int(summary.get("num_joints") or sum(1 for k in traj if k[:1] == "q" and k[1:].isdigit()))
    q = np.column_stack([traj[f"q{k}"] for k in range(1, n + 1)])
    lengths = np.asarray(summary["link_lengths_m"], dtype=float)
    if lengths.shape != (n,):
        raise ValueError(f"link_lengths_m has {lengths.size} entries, expected {n}")
    jx, jy = joint_positions(q, lengths)
    rows, interval = _stick_rows(traj["t"])
    vnames = _virtual_point_names(traj)
    labels = {p.get("name"): p.get("label", p.get("name")) for p in summary.get("points") or []}

    fig, ax = plt.subplots(figsize=STICK_FIG_IN)
    for i in rows:
        edge = i in (rows[0], rows[-1])
        colour, z = ("k", 3) if edge else (GREY, 1)
        ax.plot(jx[i], jy[i], "-o", color=colour, lw=LINE_W, ms=JOINT_MARKER_SIZE,
                mfc="white", zorder=z)
        for name in vnames:
            ax.plot(traj[f"{name}_x"][i], traj[f"{name}_y"][i], "s", color=colour,
                    ms=PATH_MARKER_SIZE, zorder=z + 1)
    ax.plot(traj["xe_x"], traj["xe_y"], "k-", lw=LINE_W * 1.5, label="end-effector path", zorder=4)
    for name in vnames:
        ax.plot(traj[f"{name}_x"], traj[f"{name}_y"], "k:", lw=LINE_W * 1.5, zorder=4,
                label=f"{labels.get(name, name)} path (\u25a0)")
    if summary.get("center") is not None:
        cx, cy = (float(c) for c in summary["center"])
        radius = float(np.hypot(traj["xe_x"][0] - cx, traj["xe_y"][0] - cy))
        ang = np.linspace(0.0, 2.0 * np.pi, CIRCLE_SEGMENTS + 1)
        ax.plot(cx + radius * np.cos(ang), cy + radius * np.sin(ang), "k--", lw=LINE_W,
                label=f"desired circle (r = {radius * M_TO_MM:.0f} mm)", zorder=2)
        ax.plot(cx, cy, "k+", zorder=2)
    ax.plot(0.0, 0.0, "k^", ms=PATH_MARKER_SIZE * 2, zorder=5)  # the base
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    what = f"(a) stick pictures, every {interval:.2g} s" if len(rows) > 1 else "(a) stick picture"
    ax.set_title(_figure_title(summary, what), fontsize="medium")
    ax.legend(fontsize="small", frameon=False, loc="best")
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def plot_displacements(target: dict[str, np.ndarray], summary: dict, out: Path) -> Path:
    """Deviation X - X^d (solid) and its target response (dashed) per point and task axis."""
    points = summary.get("points") or []
    if not points:
        raise ValueError("summary.json lists no controlled points")
    nrows = max(len(p.get("axes", [])) for p in points) or 1
    ncols = len(points)
    fig, axes = plt.subplots(nrows, ncols, squeeze=False, sharex=True,
                             figsize=(PANEL_FIG_IN[0] * ncols, PANEL_FIG_IN[1] * nrows + SUPTITLE_IN))
    t = target["t"]
    panel = "bcdefgh"  # (a) is the stick picture, as in the paper
    for c, point in enumerate(points):
        name = point["name"]
        coords = point.get("coords", "cartesian")
        axes[0, c].set_title(f"({panel[c % len(panel)]}) {point.get('label', name)}\n"
                             f"{coords} coordinates", fontsize="small")
        for r in range(nrows):
            ax = axes[r, c]
            if r >= len(point.get("axes", [])):
                ax.axis("off")
                continue
            axis = point["axes"][r]
            scale, label = AXIS_DISPLAY.get(axis, (1.0, axis))
            ax.axhline(0.0, color=GREY, lw=LINE_W / 2)
            meas = target.get(f"d{name}_{axis}")
            tgt = target.get(f"tgt_{name}_{axis}")
            if meas is not None:
                ax.plot(t, meas * scale, "k-", lw=LINE_W, label="measured")
            if tgt is not None and np.isfinite(tgt).any():
                ax.plot(t, tgt * scale, "k--", lw=LINE_W, label="target")
            elif meas is not None:
                ax.text(0.98, 0.95, "no target", transform=ax.transAxes, ha="right",
                        va="top", fontsize="x-small", color=GREY_TEXT)
            if meas is None:
                ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", va="center")
            ax.set_ylabel(f"d{label}")
            ax.tick_params(labelsize="small")
        last = min(len(point.get("axes", [])), nrows) - 1
        axes[max(last, 0), c].set_xlabel("time [s]")
        axes[max(last, 0), c].xaxis.set_tick_params(labelbottom=True)
    axes[0, 0].legend(fontsize="x-small", frameon=False, loc="best")
    fig.suptitle(_figure_title(summary, "displacements from the desired trajectory"),
                 fontsize="medium")
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def plot_run(run_dir: str | Path) -> list[Path]:
    """Write stick.png and displacements.png into run_dir and return their paths.

    Raises FileNotFoundError (naming the file) when trajectory.csv, target.csv or summary.json
    is missing. A run without virtual end-points, or with all-NaN target columns, is drawn
    with what exists.
    """
    run = Path(run_dir)
    traj = _read_csv(run / TRAJECTORY_FILE)
    target = _read_csv(run / TARGET_FILE)
    summary = _read_summary(run / SUMMARY_FILE)
    return [plot_stick(traj, summary, run / STICK_PNG),
            plot_displacements(target, summary, run / DISPLACEMENTS_PNG)]


if __name__ == "__main__":  # python -m mpic_ref.plots RUN_DIR ...
    import sys

    for arg in sys.argv[1:]:
        for png in plot_run(arg):
            print(png)
