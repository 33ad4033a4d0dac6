"""A shoe-sole tread block: three ridges under a slab, an unstructured quad mesh made with gmsh's
Python API (lengths in mm).

The slab (24 x 5 mm) is anchored on its top; the ridges (3 mm wide at the tip, 2.5 mm tall, 7 mm
apart) taper by a 7-degree draft, so that x increases along the whole lower boundary (ridge tips,
flanks and the slab's underside between them): that chain is the ``contact`` group, every part
of it may touch the substrate. Physical groups: ``contact``, ``anchor`` (the slab's top), ``body``.

With ``--3d`` the same section, drawn in the (x, z) plane (z up), is extruded along y over
``DEPTH`` into hexahedra (``extrude(..., recombine=True)``: a structured layer of hexes per
quad), centred on y = 0 with an even number of layers, so that a line of contact nodes lies on
y = 0 for the kymograph; the groups are the extruded faces.

    python examples/parts/tread_block.py -o parts/tread [--quick] [--3d]
    detachwave run parts/tread/tread_block.toml -o parts/tread/run
    detachwave analyze parts/tread/run/result.nc -o parts/tread/analysis
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _part import finish, generate, main, size_field, start  # noqa: E402

WIDTH, SLAB, RIDGE_H, RIDGE_W, PITCH, N_RIDGES = 24.0, 5.0, 2.5, 3.0, 7.0, 3      # mm
DRAFT = math.radians(7.0)
DEPTH = 4.0                                                                    # mm, --3d: extent along y
SIZES = {"h_contact": 0.2, "h_far": 0.5}                                       # mm
QUICK = {"h_contact": 0.5, "h_far": 1.0}
RUN = {"loading": {"indentation_depth": 0.3e-3, "indentation_time": 1.0e-3, "hold_time": 1.0e-3,
                   "sliding_velocity": 1.0, "sliding_time": 4.0e-3},
       "output": {"frame_interval": 4.0e-6, "kymograph_spacing": 2.0e-4}}
QUICK_RUN = {"loading": {**RUN["loading"], "indentation_time": 0.6e-3, "hold_time": 0.4e-3, "sliding_time": 0.8e-3},
             "output": {"frame_interval": 1.0e-5, "kymograph_spacing": 5.0e-4}}


def outline() -> list[tuple[float, float]]:
    """The lower boundary from x = -WIDTH/2 to WIDTH/2 (ridge tips on y = 0), then the slab's top."""
    half, dx = WIDTH / 2, RIDGE_H * math.tan(DRAFT)
    points = [(-half, RIDGE_H)]
    for k in range(N_RIDGES):
        c = (k - (N_RIDGES - 1) / 2) * PITCH
        points += [(c - RIDGE_W / 2 - dx, RIDGE_H), (c - RIDGE_W / 2, 0.0), (c + RIDGE_W / 2, 0.0),
                   (c + RIDGE_W / 2 + dx, RIDGE_H)]
    return points + [(half, RIDGE_H), (half, RIDGE_H + SLAB), (-half, RIDGE_H + SLAB)]


def build(out: Path, h_contact: float, h_far: float, run: dict | None = None, gui=False, three_d: bool = False):
    name = "tread_block_3d" if three_d else "tread_block"
    gmsh = start(name)
    geo = gmsh.model.geo
    if three_d:                                 # the section in the (x, z) plane at y = -DEPTH/2
        pts = [geo.addPoint(x, -DEPTH / 2, z) for x, z in outline()]
    else:
        pts = [geo.addPoint(x, y, 0) for x, y in outline()]
    lines = [geo.addLine(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]
    surface = geo.addPlaneSurface([geo.addCurveLoop(lines)])
    n_lower = len(pts) - 3                      # lines along the lower boundary
    up = "z" if three_d else "y"
    if three_d:
        layers = 2 * max(1, round(DEPTH / (2 * h_far)))
        out_tags = geo.extrude([(2, surface)], 0, DEPTH, 0, numElements=[layers], recombine=True)
        geo.synchronize()
        volume = [t for d, t in out_tags if d == 3]
        sides = [t for d, t in out_tags if d == 2][1:]          # after the far face: one per line, in order
        gmsh.model.addPhysicalGroup(2, sides[:n_lower], name="contact")
        gmsh.model.addPhysicalGroup(2, [sides[n_lower + 1]], name="anchor")
        gmsh.model.addPhysicalGroup(3, volume, name="body")
    else:
        geo.synchronize()
        gmsh.model.addPhysicalGroup(1, lines[:n_lower], name="contact")
        gmsh.model.addPhysicalGroup(1, [lines[n_lower + 1]], name="anchor")      # the slab's top
        gmsh.model.addPhysicalGroup(2, [surface], name="body")
    size_field(gmsh, f"Min({h_far}, {h_contact} + 0.2 * {up})")      # fine at the ridge tips, coarser up
    generate(gmsh, 3 if three_d else 2)
    config = {"geometry": {"element_size_contact": h_contact * 1e-3}, **(run or RUN)}
    if three_d:
        config["output"] = {**config.get("output", {}), "contact_map_interval": 0.0}
    return finish(gmsh, Path(out), name, config, gui)


if __name__ == "__main__":
    main(__doc__, build, SIZES, QUICK, RUN, QUICK_RUN, three_d=True)
