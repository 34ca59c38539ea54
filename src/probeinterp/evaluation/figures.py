"""Figures in the paper's layout (scenes, Fig 5; triangulations, Fig 3; ...) and the volume scenes' views."""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..core.names import REALTIME_PROBE  # noqa: E402
from ..core.panorama import read_exr, signed_error, to_ldr  # noqa: E402
from ..scene.config import TRAINING_POINTS, Scene  # noqa: E402
from ..scene.triangulation import Triangulation  # noqa: E402

if TYPE_CHECKING:
    import pandas as pd


def _grid_of_axes(count: int, cols: int, size: tuple[float, float]):
    rows = int(np.ceil(count / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(size[0] * cols, size[1] * rows), squeeze=False)
    for ax in axes.ravel()[count:]:
        ax.axis("off")
    return fig, axes.ravel()


def save(fig, path: str | Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def plot_triangulations(scenes: list[Scene], triangulations: list[Triangulation], path: str | Path) -> None:
    """Per scene: ROI, training grid, Delaunay triangles over the probes, and points A-D; a volume scene's
    tetrahedra in a 3-D view (height up)."""
    fig, axes = _grid_of_axes(len(scenes), min(3, len(scenes)), (4.5, 4.5))
    for k, (ax, scene, tri) in enumerate(zip(axes, scenes, triangulations)):
        if tri.dimension == 3:
            ax.remove()
            _plot_tetrahedra(fig.add_subplot(*ax.get_subplotspec().get_gridspec().get_geometry(), k + 1,
                                             projection="3d"), scene, tri)
            continue
        for polygon in scene.roi_polygons:
            closed = np.vstack([polygon, polygon[:1]])
            ax.fill(closed[:, 0], closed[:, 1], color="0.93", zorder=0)
        grid = np.array(list(scene.grid.values()))
        ax.scatter(grid[:, 0], grid[:, 1], s=2, color="0.6", label="training grid", zorder=1)
        ax.triplot(tri.positions[:, 0], tri.positions[:, 1], tri.simplices, color="tab:blue", lw=0.8, zorder=2)
        ax.scatter(tri.positions[:, 0], tri.positions[:, 1], s=14, color="tab:blue", label="probes", zorder=3)
        for name, xz in scene.points.items():
            colour = "tab:green" if name in TRAINING_POINTS else "tab:red"
            ax.scatter(*xz, marker="*", s=90, color=colour, zorder=4)
            ax.annotate(name, xz, xytext=(4, 4), textcoords="offset points", fontsize=9, weight="bold")
        ax.set_title(f"{scene.name}: {len(tri.ids)} probes, {len(tri.simplices)} triangles, {len(grid)} grid points",
                     fontsize=9)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
        ax.set_aspect("equal")
    axes[0].legend(loc="lower left", fontsize=7)
    save(fig, path)


def _plot_tetrahedra(ax, scene: Scene, tri: Triangulation) -> None:
    """A volume scene in 3-D, drawn as (x, z, y) so that height is up: the tetrahedra's edges, the probes
    coloured by height, the training grid and points A-D."""
    edges = {tuple(sorted((int(s[i]), int(s[j])))) for s in tri.simplices for i in range(4) for j in range(i + 1, 4)}
    for a, b in sorted(edges):
        (x0, y0, z0), (x1, y1, z1) = tri.positions[a], tri.positions[b]
        ax.plot([x0, x1], [z0, z1], [y0, y1], color="tab:blue", lw=0.4, alpha=0.5)
    grid = np.array(list(scene.grid.values()))
    ax.scatter(grid[:, 0], grid[:, 2], grid[:, 1], s=2, color="0.6", depthshade=False)
    ax.scatter(tri.positions[:, 0], tri.positions[:, 2], tri.positions[:, 1], s=16, c=tri.positions[:, 1],
               cmap="viridis", depthshade=False)
    for name, (x, y, z) in scene.points.items():
        ax.scatter([x], [z], [y], marker="*", s=90, color="tab:green" if name in TRAINING_POINTS else "tab:red")
        ax.text(x, z, y, f" {name}", fontsize=9, weight="bold")
    ax.set_title(f"{scene.name}: {len(tri.ids)} probes, {len(tri.simplices)} tetrahedra, {len(grid)} grid points",
                 fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_zlabel("height y [m]")
    ax.view_init(elev=18, azim=-60)


def plot_error_by_height(frames: dict[str, "pd.DataFrame"], methods: list[str], path: str | Path,
                         metrics: tuple[str, ...] = ("mse", "lpips"), bins: int = 4) -> None:
    """Volume scenes: each held-out point's error against its height (dots) and the mean over `bins`
    equal height bands (lines), per method; one row per scene, one column per metric."""
    fig, axes = plt.subplots(len(frames), len(metrics), figsize=(5 * len(metrics), 3.4 * len(frames)), squeeze=False)
    colours = {m: f"C{k}" for k, m in enumerate(methods)}
    for row, (scene, frame) in zip(axes, frames.items()):
        edges = np.linspace(frame["y"].min(), frame["y"].max(), bins + 1)
        centres = (edges[:-1] + edges[1:]) / 2
        band = np.clip(np.digitize(frame["y"], edges[1:-1]), 0, bins - 1)
        for ax, metric in zip(row, metrics):
            for method in methods:
                mine = frame["method"] == method
                ax.scatter(frame.loc[mine, "y"], frame.loc[mine, metric], s=8, alpha=0.35, color=colours[method])
                means = [frame.loc[mine & (band == b), metric].mean() for b in range(bins)]
                ax.plot(centres, means, "-o", ms=3, lw=1.2, color=colours[method], label=method)
            ax.set_title(f"{scene}: held-out {metric.upper()} by height", fontsize=10)
            ax.set_xlabel("height y [m]")
            ax.set_ylabel(metric.upper())
            ax.grid(alpha=0.3)
        row[0].legend(fontsize=7, ncol=2)
    save(fig, path)


def plot_scenes(names: list[str], panoramas: list[str | Path], exposures: list[float], path: str | Path) -> None:
    """One LDR panorama per scene (paper Fig 5)."""
    fig, axes = _grid_of_axes(len(names), 1, (8, 4.2))
    for ax, name, pano, exposure in zip(axes, names, panoramas, exposures):
        rgb, position = read_exr(pano)
        ax.imshow(to_ldr(rgb, exposure), interpolation="bilinear")
        where = "" if position is None else f" at ({position[0]:.1f}, {position[1]:.1f}, {position[2]:.1f})"
        ax.set_title(f"{name}{where}", fontsize=10)
        ax.axis("off")
    save(fig, path)


def plot_loss_curves(histories: dict[tuple[str, str], "pd.DataFrame"], path: str | Path) -> None:
    """Paper Fig 4: loss per epoch of both CNNs, one panel per scene (log scale); a model trained with a
    validation split also has its validation MSE, dashed in the same colour."""
    scenes = sorted({scene for scene, _ in histories}, key=[s for s, _ in histories].index)
    fig, axes = _grid_of_axes(len(scenes), min(3, len(scenes)), (4.2, 3.2))
    for ax, scene in zip(axes, scenes):
        for (s, model), history in histories.items():
            if s == scene:
                line, = ax.plot(history["epoch"], history["loss"], label=model.upper())
                if "val_loss" in history:
                    ax.plot(history["epoch"], history["val_loss"], linestyle="--", color=line.get_color(),
                            label=f"{model.upper()} validation")
        ax.set_yscale("log")
        ax.set_title(scene, fontsize=10)
        ax.set_xlabel("epoch")
        ax.set_ylabel("MSE loss (0-255 scale)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    save(fig, path)


def plot_predictions(panels: dict[str, dict[str, dict[str, np.ndarray]]], path: str | Path,
                     error_path: str | Path) -> None:
    """Paper Fig 6: per scene and point (one in the training set, one outside), ground truth and each
    method's LDR map; and the signed error maps (grey = correct, colour = error)."""
    rows = [(scene, point) for scene, points in panels.items() for point in points]
    columns = list(next(iter(next(iter(panels.values())).values())))
    for target, signed in ((path, False), (error_path, True)):
        fig, axes = plt.subplots(len(rows), len(columns), figsize=(2.6 * len(columns), 1.45 * len(rows)),
                                 squeeze=False)
        for r, (scene, point) in enumerate(rows):
            images = panels[scene][point]
            truth = images["ground truth"]
            for c, name in enumerate(columns):
                ax = axes[r, c]
                image = images[name]
                if signed:
                    image = signed_error(image, truth)
                ax.imshow(image, interpolation="bilinear")
                ax.set_xticks([])
                ax.set_yticks([])
                if r == 0:
                    ax.set_title(name, fontsize=9)
                if c == 0:
                    ax.set_ylabel(f"{scene}\n{point}", fontsize=8)
        save(fig, target)


def plot_tradeoff(frame: "pd.DataFrame", path: str | Path) -> None:
    """Time per prediction against held-out MSE, FLIP and LPIPS, per scene; the Pareto front (time, MSE) joined."""
    from matplotlib.ticker import NullFormatter

    scenes = list(dict.fromkeys(frame["scene"]))
    colours = {m: f"C{k}" for k, m in enumerate(dict.fromkeys(frame["method"]))}
    metrics = ("heldout_mse", "heldout_flip", "heldout_lpips")
    fig, axes = plt.subplots(len(metrics), len(scenes), figsize=(3.6 * len(scenes), 3.2 * len(metrics)), squeeze=False)
    for c, scene in enumerate(scenes):
        group = frame[frame["scene"] == scene].sort_values("total_ms")
        for r, metric in enumerate(metrics):
            ax = axes[r, c]
            for _, row in group.iterrows():
                ax.scatter(row["total_ms"], row[metric], s=40, color=colours[row["method"]],
                           marker="o" if row["pareto"] else "x")
                ax.annotate(row["method"], (row["total_ms"], row[metric]), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")
            if r == 0:
                front = group[group["pareto"]]
                ax.plot(front["total_ms"], front[metric], "k--", lw=0.8, label="Pareto front (o)")
                ax.set_title(scene, fontsize=10)
                ax.legend(fontsize=7)
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_xlabel("time per prediction [ms]")
            ax.set_ylabel(metric.replace("heldout_", "held-out ").upper())
            ax.grid(alpha=0.3)
    save(fig, path)


def plot_smoothness(changes: dict[str, dict[str, np.ndarray]], path: str | Path) -> None:
    """Frame-to-frame map change along the render-loop path, per scene: methods against ground truth."""
    fig, axes = _grid_of_axes(len(changes), 1, (9, 2.6))
    for ax, (scene, by_method) in zip(axes, changes.items()):
        for method, change in by_method.items():
            styles = {REALTIME_PROBE: {"color": "0.6", "lw": 1.5, "label": "ground truth, with render noise"},
                      f"{REALTIME_PROBE} (noise removed)": {"color": "k", "lw": 2, "label": "ground truth, noise removed"}}
            style = styles.get(method, {"lw": 1, "label": method})
            ax.plot(np.arange(1, len(change) + 1), change, **style)
        ax.set_title(scene, fontsize=10)
        ax.set_xlabel("frame")
        ax.set_ylabel("RMS change (LDR)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=3)
    save(fig, path)


def plot_cnn_study(frame: "pd.DataFrame", path: str | Path) -> None:
    """The CNN study (evaluation.study): per scene (columns), held-out MSE and LPIPS as ratios to IDW's and
    sharpness at A-D (rows), one marker per model at each setting; grey bars: the noise floor's value (a
    ratio below it is beyond what the truth's noise can tell; sharpness' ceiling)."""
    scenes, settings = list(dict.fromkeys(frame["scene"])), list(dict.fromkeys(frame["setting"]))
    panels = [("heldout", "mse", "held-out MSE / IDW"), ("heldout", "lpips", "held-out LPIPS / IDW"),
              ("points", "sharpness", "sharpness at A-D (1: the truth's)")]
    fig, axes = plt.subplots(len(panels), len(scenes), figsize=(1.2 + 0.55 * len(settings) * len(scenes), 8.5),
                             squeeze=False, sharex=True)
    x = np.arange(len(settings))
    for col, scene in enumerate(scenes):
        for row, (point_set, metric, label) in enumerate(panels):
            ax = axes[row, col]
            rows = frame[(frame["scene"] == scene) & (frame["set"] == point_set)]
            ratio = metric != "sharpness"
            for k, (model, group) in enumerate(rows.groupby("model", sort=False)):
                at = group.set_index("setting").reindex(settings)
                value = at[metric] / at[f"idw_{metric}"] if ratio else at[metric]
                ax.plot(x + 0.12 * (k - 0.5), value, "o", label=model)
            floor = rows.groupby("setting")[[f"noise_floor_{metric}", f"idw_{metric}"]].first().reindex(settings)
            level = floor.iloc[:, 0] / floor.iloc[:, 1] if ratio else floor.iloc[:, 0]
            ax.bar(x, level, width=0.7, color="0.85", zorder=0, label="noise floor")
            ax.axhline(1.0, color="0.3", lw=0.8, ls="--")
            if ratio:  # ratios to IDW span orders of magnitude between settings
                ax.set_yscale("log")
            ax.set_ylabel(label if col == 0 else "")
            if row == 0:
                ax.set_title(scene)
            if row == len(panels) - 1:
                ax.set_xticks(x, settings, rotation=45, ha="right")
    axes[0, 0].legend(fontsize=7)
    save(fig, path)
