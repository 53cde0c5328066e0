"""The top view of an arena on a matplotlib Axes: walls, boxes, ramp, thermal objects, wall
band (m, x east, y north, the arena centred on ``centre_m``). Paths and markers are drawn on
top by each plot."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.axes import Axes

from cyborgsim.scenario.spec import ThermalObjectSpec
from cyborgsim.worlds.arenas import Box, Ramp

Marker = tuple[str, str, float]  # matplotlib marker, colour, size (pt)


@dataclasses.dataclass(frozen=True)
class ObjectStyle:
    """How thermal objects are marked: by kind (``person_*`` counts as ``person``), else
    ``default``; ``edge``: a thin black edge; ``names``: each object's name beside it, offset
    by ``name_offset_pt``."""

    by_kind: Mapping[str, Marker] = dataclasses.field(default_factory=dict)
    default: Marker = ("^", "tab:red", 8)
    edge: bool = False
    names: bool = True
    name_offset_pt: tuple[float, float] = (4, 4)

    def marker(self, kind: str) -> Marker:
        return self.by_kind.get("person" if kind.startswith("person") else kind, self.default)


# Every object by kind, edged and named (the search map).
BY_KIND = ObjectStyle({"person": ("*", "tab:red", 16), "warm_air_patch": ("o", "gold", 10),
                       "ceiling_lamp": ("P", "orange", 10), "ac_unit": ("s", "brown", 9)},
                      ("^", "purple", 9), edge=True, name_offset_pt=(5, 4))


def draw_arena(ax: Axes, size_m: Sequence[float], boxes: Sequence[Box] = (),
               ramp: Ramp | None = None, objects: Sequence[ThermalObjectSpec] = (),
               object_style: ObjectStyle = ObjectStyle(), *,
               centre_m: tuple[float, float] = (0.0, 0.0), wall_lw: float = 1.5,
               wall_colour: str = "0.3", box_colour: str = "0.7",
               band_m: float | None = None) -> None:
    """Draw the arena of ``size_m`` (x, y, m): its walls (``wall_lw``, ``wall_colour``), the
    boxes (filled ``box_colour``, turned by their yaw), the ramp's footprint (hatched), the
    thermal objects (a scenario's, marked in ``object_style``) and,
    with ``band_m``, the wall band (dotted, ``band_m`` inside the walls)."""
    sx, sy = size_m
    x0, y0 = centre_m[0] - sx / 2, centre_m[1] - sy / 2
    ax.add_patch(plt.Rectangle((x0, y0), sx, sy, fill=False, lw=wall_lw, color=wall_colour))
    if band_m is not None:
        ax.add_patch(plt.Rectangle((x0 + band_m, y0 + band_m), sx - 2 * band_m,
                                   sy - 2 * band_m, fill=False, lw=0.6, ls=":", color="0.5"))
    for b in boxes:
        ax.add_patch(plt.Rectangle((b.x_m - b.length_m / 2, b.y_m - b.width_m / 2), b.length_m,
                                   b.width_m, angle=b.yaw_deg, rotation_point="center",
                                   color=box_colour))
    if ramp is not None:
        run_m = ramp.length_m * math.cos(math.radians(ramp.incline_deg))
        ax.add_patch(plt.Rectangle((ramp.x_start_m, ramp.y_center_m - ramp.width_m / 2), run_m,
                                   ramp.width_m, fill=False, hatch="//", lw=0.8, color="0.5"))
    draw_objects(ax, objects, object_style)


def draw_objects(ax: Axes, objects: Sequence[ThermalObjectSpec],
                 style: ObjectStyle = ObjectStyle()) -> None:
    """Mark a scenario's thermal objects in ``style``
    (``draw_arena`` does; a plot that marks them above its paths calls this after them)."""
    edge = {"mec": "k", "mew": 0.5} if style.edge else {}
    for o in objects:
        m, c, s = style.marker(o.kind)
        ax.plot(o.x_m, o.y_m, m, color=c, ms=s, **edge)
        if style.names:
            ax.annotate(o.name, (o.x_m, o.y_m), fontsize=7,
                        xytext=style.name_offset_pt, textcoords="offset points")
