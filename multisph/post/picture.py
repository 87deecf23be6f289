"""Quick PNG snapshots of particle fields, rendered off-screen with matplotlib's Agg backend."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import BoundaryNorm, ListedColormap, Normalize
from matplotlib.figure import Figure

from multisph.io._atomic import atomic_open

__all__ = ["CATEGORY_COLORS", "category_color", "picture_figure", "write_picture"]

_FIG_SIZE = (8.0, 6.0)  # inches
_DPI = 100
_AXES_FRACTION = 0.75  # rough share of the figure width/height taken by the axes
#: Colours of categorical fields (materials), cycled: matplotlib's "tab10".
CATEGORY_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                   "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")


# the units of the particles' fields on colour bars
FIELD_UNITS = {"speed": "m/s", "velocity": "m/s", "density": "kg/m^3", "pressure": "Pa",
               "temperature": "K", "enthalpy": "J/kg", "kinematic_viscosity": "m^2/s",
               "rest_density": "kg/m^3"}


_OBSTACLE_RGBA = (0.35, 0.35, 0.35, 1.0)  # obstacles among the fluid, darker than the walls


def _walls_and_obstacles(boundary: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A 3D boundary's points split into the walls (within 3 % of the extent of the boundary's
    bounding box faces: a container) and the obstacles inside; a 2D boundary is all walls."""
    if boundary.shape[0] == 0 or boundary.shape[1] != 3:
        return boundary, boundary[:0]
    lo, hi = boundary.min(axis=0), boundary.max(axis=0)
    margin = 0.03 * float(np.max(hi - lo))
    wall = np.any((boundary - lo < margin) | (hi - boundary < margin), axis=1)
    return boundary[wall], boundary[~wall]


def field_label(field_name: str) -> str:
    """A colour bar's label: the field and its unit (``pressure [Pa]``)."""
    unit = FIELD_UNITS.get(field_name)
    return f"{field_name} [{unit}]" if unit else field_name


def category_color(index: int, palette=None) -> str:
    """The colour of category (material) ``index``: the scene's material ``color`` where given
    (``palette``: the materials' list of [r, g, b] or None entries), else a categorical one."""
    from matplotlib.colors import to_hex

    if palette is not None and index < len(palette) and palette[index] is not None:
        return to_hex(palette[index])
    return CATEGORY_COLORS[index % len(CATEGORY_COLORS)]


def _as_points(name: str, pts: np.ndarray) -> np.ndarray:
    """Validate an (N, 2) or (N, 3) array of positions and return it as float64."""
    arr = np.asarray(pts, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        raise ValueError(f"{name} must have shape (N, 2) or (N, 3), got {arr.shape}")
    return arr


def _marker_area(
    n_total: int, dim: int, lo: np.ndarray, hi: np.ndarray, extent_3d: float | None
) -> float:
    """Scatter marker area (points^2) so that particles roughly tile the drawn domain."""
    if n_total == 0:
        return 4.0
    width = np.maximum(hi - lo, 1e-12)
    axes_w = _FIG_SIZE[0] * 72.0 * _AXES_FRACTION
    axes_h = _FIG_SIZE[1] * 72.0 * _AXES_FRACTION
    pt_per_unit = min(axes_w / width[0], axes_h / width[1])
    if dim == 3 and extent_3d is not None and extent_3d > 0:
        spacing = (width[0] * width[1] * extent_3d / n_total) ** (1.0 / 3.0)
    else:
        spacing = math.sqrt(width[0] * width[1] / n_total)
    diameter = spacing * pt_per_unit
    return float(np.clip(diameter**2, 0.05, 400.0))


_Bounds = tuple[Sequence[float] | np.ndarray, Sequence[float] | np.ndarray]


def write_picture(
    path: str | os.PathLike[str],
    points: np.ndarray,
    values: np.ndarray,
    *,
    field_name: str,
    title: str,
    boundary_points: np.ndarray | None = None,
    bounds: _Bounds | None = None,
    value_range: tuple[float, float] | None = None,
    categories: Sequence[str] | None = None,
    cmap: str = "viridis",
    palette: Sequence | None = None,
    colors: np.ndarray | None = None,
) -> None:
    """Render fluid particles coloured by ``values`` (with a colour bar) to a PNG file.

    Boundary particles are drawn in grey underneath.  3D data is shown as an orthographic
    x-y projection with the highest-z particles on top.  ``bounds`` = ``(lo, hi)`` fixes
    the plotted x-y range; otherwise it is fitted to the data.  ``value_range`` fixes the
    colour scale (otherwise the data's range).  With ``categories`` the values are integer
    codes 0..k-1 drawn in distinct colours (``palette``: the materials' own colours, see
    :func:`category_color`), and the colour bar names them; ``colors`` draws given RGB
    colours instead (see :func:`picture_figure`).  The file is
    written atomically and pyplot's global state is never touched.
    """
    fig = picture_figure(points, values, field_name=field_name, title=title,
                         boundary_points=boundary_points, bounds=bounds, colors=colors,
                         value_range=value_range, categories=categories, cmap=cmap,
                         palette=palette)
    with atomic_open(path) as fh:
        fig.savefig(fh, format="png", dpi=_DPI)


def picture_figure(
    points: np.ndarray,
    values: np.ndarray,
    *,
    field_name: str,
    title: str,
    boundary_points: np.ndarray | None = None,
    bounds: _Bounds | None = None,
    value_range: tuple[float, float] | None = None,
    categories: Sequence[str] | None = None,
    cmap: str = "viridis",
    colors: np.ndarray | None = None,
    palette: Sequence | None = None,
) -> Figure:
    """The matplotlib figure (800 x 600 pixels, with an Agg canvas) of :func:`write_picture`.

    ``colors`` (N x 3 RGB in [0, 1]) draws the particles in given colours instead of mapping
    ``values``; with ``categories`` the legend then names the colours of the categories (the
    mixed colours of volume fractions).
    """
    pts = _as_points("points", points)
    vals = np.asarray(values, dtype=np.float64).reshape(-1)
    if vals.shape[0] != pts.shape[0]:
        raise ValueError(f"values has {vals.shape[0]} entries for {pts.shape[0]} points")
    bnd = (
        _as_points("boundary_points", boundary_points)
        if boundary_points is not None
        else np.empty((0, pts.shape[1]))
    )
    dim = max(pts.shape[1], bnd.shape[1])

    if colors is not None:
        colors = np.clip(np.asarray(colors, dtype=np.float64).reshape(-1, 3), 0.0, 1.0)
        if colors.shape[0] != pts.shape[0]:
            raise ValueError(f"colors has {colors.shape[0]} rows for {pts.shape[0]} points")
    if pts.shape[1] == 3:  # draw far (low z) first, near (high z) last
        order = np.argsort(pts[:, 2], kind="stable")
        pts, vals = pts[order], vals[order]
        if colors is not None:
            colors = colors[order]
    if bnd.shape[1] == 3:
        bnd = bnd[np.argsort(bnd[:, 2], kind="stable")]

    all_xy = np.concatenate([pts[:, :2], bnd[:, :2]])
    if bounds is not None:
        lo = np.asarray(bounds[0], dtype=np.float64)[:2]
        hi = np.asarray(bounds[1], dtype=np.float64)[:2]
    elif all_xy.shape[0] > 0:
        lo, hi = all_xy.min(axis=0), all_xy.max(axis=0)
        pad = 0.03 * np.maximum(hi - lo, 1e-9)
        pad = np.where(hi - lo > 0, pad, 0.5)
        lo, hi = lo - pad, hi + pad
    else:
        lo, hi = np.zeros(2), np.ones(2)

    extent_z: float | None = None
    if dim == 3:
        zs = np.concatenate([p[:, 2] for p in (pts, bnd) if p.shape[1] == 3])
        if zs.size:
            extent_z = float(zs.max() - zs.min())
        if bounds is not None and len(bounds[0]) >= 3 and len(bounds[1]) >= 3:
            extent_z = float(bounds[1][2]) - float(bounds[0][2])
    size = _marker_area(all_xy.shape[0], dim, lo, hi, extent_z)

    finite = vals[np.isfinite(vals)]
    if value_range is not None:
        vmin, vmax = float(value_range[0]), float(value_range[1])
    elif finite.size:
        vmin, vmax = float(finite.min()), float(finite.max())
    else:
        vmin, vmax = 0.0, 1.0
    if vmax - vmin <= 1e-9 * max(abs(vmin), abs(vmax)):  # constant up to round-off
        vmin, vmax = vmin - 0.5, vmax + 0.5
    colormap: str | ListedColormap = cmap
    norm: Normalize = Normalize(vmin=vmin, vmax=vmax)
    if categories is not None:
        k = max(len(categories), 1)
        colormap = ListedColormap([category_color(i, palette) for i in range(k)])
        norm = BoundaryNorm(np.arange(k + 1) - 0.5, k)

    fig = Figure(figsize=_FIG_SIZE, dpi=_DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    walls, obstacles = _walls_and_obstacles(bnd)
    if walls.shape[0]:
        ax.scatter(walls[:, 0], walls[:, 1], s=size, c="0.6", marker="o", linewidths=0)
    if obstacles.shape[0]:
        # obstacles inside the fluid: drawn with the fluid, far to near, so that the fluid in
        # front hides them and they hide the fluid behind
        from matplotlib import colormaps
        from matplotlib.cm import ScalarMappable

        mapped = colormaps[colormap] if isinstance(colormap, str) else colormap
        rgba = (np.column_stack([colors, np.ones(len(colors))]) if colors is not None
                else mapped(norm(vals)))
        xyz = np.concatenate([pts, obstacles])
        rgb = np.concatenate([rgba, np.tile(_OBSTACLE_RGBA, (len(obstacles), 1))])
        order = np.argsort(xyz[:, 2], kind="stable")
        ax.scatter(xyz[order, 0], xyz[order, 1], s=size, c=rgb[order], marker="o",
                   linewidths=0)
        sc = None
        if colors is None:
            sc = ScalarMappable(norm=norm, cmap=mapped)
            sc.set_array(np.asarray([]))
        else:
            for i, name in enumerate(categories or []):
                ax.scatter([], [], s=40, c=[category_color(i, palette)], label=name)
            if categories:
                ax.legend(title=field_name, loc="upper right", fontsize="small")
    elif colors is not None:
        ax.scatter(pts[:, 0], pts[:, 1], s=size, c=colors, marker="o", linewidths=0)
        for i, name in enumerate(categories or []):
            ax.scatter([], [], s=40, c=[category_color(i, palette)], label=name)
        if categories:
            ax.legend(title=field_name, loc="upper right", fontsize="small")
        sc = None
    else:
        sc = ax.scatter(
            pts[:, 0],
            pts[:, 1],
            s=size,
            c=vals,
            cmap=colormap,
            norm=norm,
            marker="o",
            linewidths=0,
        )
    if sc is not None and categories is not None:
        bar = fig.colorbar(sc, ax=ax, label=field_name, ticks=np.arange(len(categories)))
        bar.ax.set_yticklabels([str(c) for c in categories])
    elif sc is not None:
        bar = fig.colorbar(sc, ax=ax, label=field_label(field_name))
        formatter = bar.ax.yaxis.get_major_formatter()
        if hasattr(formatter, "set_useOffset"):  # plain numbers, no "1e-10+4e2" offset
            formatter.set_useOffset(False)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(title)
    return fig
