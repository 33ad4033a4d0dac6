"""The paper's half-disk (R = 20 mm, anchored along its diameter) as an unstructured quad mesh
made with gmsh's Python API: what a user's own part looks like to detachwave.

The element size follows the built-in mesh's (detachwave.mesh.generate.half_disk): h_contact
along the arc over |x| <= fine_zone/2, growing by ~15 % per element away from it and from the arc
up to h_far (``--grading``: the growth in mm per mm, default 0.15; the built-in O-grid keeps its
fine columns through the body, so a smaller grading comes closer to its element count). Physical groups: ``contact`` (the arc), ``anchor`` (the diameter), ``body``.

    python examples/parts/half_disk.py -o parts/half_disk            # h = 0.1 mm, the demo's case
    python examples/parts/half_disk.py -o parts/half_disk --quick    # h = 0.5 mm, a short run
    detachwave run parts/half_disk/half_disk.toml -o parts/half_disk/run
    detachwave analyze parts/half_disk/run/result.nc -o parts/half_disk/analysis
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _part import finish, generate, main, size_field, start  # noqa: E402

R = 20.0                                        # mm
# mm; grading: how fast the size grows away from the arc and the zone (mm per mm)
SIZES = {"h_contact": 0.1, "h_far": 1.0, "fine_zone": 24.0, "grading": 0.15}
QUICK = {"h_contact": 0.5, "h_far": 2.0, "fine_zone": 12.0, "grading": 0.15}
QUICK_RUN = {"loading": {"indentation_time": 1.0e-3, "hold_time": 0.5e-3, "sliding_time": 1.0e-3},
             "output": {"frame_interval": 5.0e-6, "kymograph_spacing": 5.0e-4}}


def build(out: Path, h_contact: float, h_far: float, fine_zone: float, run: dict | None = None, gui=False,
          grading: float = 0.15):
    """Mesh the half-disk (sizes in mm; ``grading`` in mm of element size per mm of distance)
    into out/half_disk.msh and write out/half_disk.toml."""
    gmsh = start("half_disk")
    geo = gmsh.model.geo
    centre, low = geo.addPoint(0, R, 0), geo.addPoint(0, 0, 0)        # a node at the lowest point
    left, right = geo.addPoint(-R, R, 0), geo.addPoint(R, R, 0)
    arcs = [geo.addCircleArc(left, centre, low), geo.addCircleArc(low, centre, right)]
    diameter = geo.addLine(right, left)
    surface = geo.addPlaneSurface([geo.addCurveLoop(arcs + [diameter])])
    geo.synchronize()
    gmsh.model.addPhysicalGroup(1, arcs, name="contact")
    gmsh.model.addPhysicalGroup(1, [diameter], name="anchor")
    gmsh.model.addPhysicalGroup(2, [surface], name="body")
    # h_contact on the arc inside the fine zone, + grading mm per mm away from the arc and from the zone
    away = f"Max(Abs({R} - Sqrt(x*x + (y - {R})*(y - {R}))), Max(0, Abs(x) - {fine_zone / 2}))"
    size_field(gmsh, f"Min({h_far}, {h_contact} + {grading} * {away})")
    generate(gmsh, 2)
    config = {"geometry": {"element_size_contact": h_contact * 1e-3}, **(run or {})}
    return finish(gmsh, Path(out), "half_disk", config, gui)


if __name__ == "__main__":
    main(__doc__, build, SIZES, QUICK, None, QUICK_RUN)
