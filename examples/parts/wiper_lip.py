"""A windscreen-wiper blade's lip: head, hinge and tapered lip with a rounded tip, an
unstructured quad mesh made with gmsh's Python API (lengths in mm).

The head (5 x 2 mm, held in the blade's frame) is anchored on its top; a 0.7 mm hinge joins it to
the lip, which tapers from 1.4 mm to a tip of radius 0.1 mm on the glass. The ``contact`` group is
the lip's two flanks and the tip (x increases along them); ``anchor`` the head's top; ``body``.

    python examples/parts/wiper_lip.py -o parts/wiper [--quick]
    detachwave run parts/wiper/wiper_lip.toml -o parts/wiper/run
    detachwave analyze parts/wiper/run/result.nc -o parts/wiper/analysis
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _part import finish, generate, main, size_field, start  # noqa: E402

TIP_R, LIP_TOP, LIP_W, HINGE_W, HINGE_TOP, HEAD_W, HEAD_TOP = 0.1, 5.5, 1.4, 0.7, 7.0, 5.0, 9.0   # mm
SIZES = {"h_contact": 0.04, "h_far": 0.25}                                                      # mm
QUICK = {"h_contact": 0.08, "h_far": 0.4}
RUN = {"loading": {"indentation_depth": 0.4e-3, "indentation_time": 1.0e-3, "hold_time": 1.0e-3,
                   "sliding_velocity": 0.5, "sliding_time": 4.0e-3},
       "output": {"frame_interval": 4.0e-6, "kymograph_spacing": 2.0e-5}}
QUICK_RUN = {"loading": {**RUN["loading"], "indentation_time": 0.6e-3, "hold_time": 0.4e-3, "sliding_time": 0.8e-3},
             "output": {"frame_interval": 1.0e-5, "kymograph_spacing": 5.0e-5}}


def build(out: Path, h_contact: float, h_far: float, run: dict | None = None, gui=False):
    gmsh = start("wiper_lip")
    geo = gmsh.model.geo
    p = lambda x, y: geo.addPoint(x, y, 0)                      # noqa: E731
    # the flanks are tangent to the tip's circle (centre (0, TIP_R)): tangent points at angle t
    t = math.atan2(LIP_TOP - TIP_R, LIP_W / 2) - math.acos(TIP_R / math.hypot(LIP_W / 2, LIP_TOP - TIP_R))
    centre, low = p(0, TIP_R), p(0, 0)
    tip_l, tip_r = p(-TIP_R * math.cos(t), TIP_R * (1 + math.sin(t))), p(TIP_R * math.cos(t), TIP_R * (1 + math.sin(t)))
    # counter-clockwise from the tip's lowest point
    chain = [tip_r, p(LIP_W / 2, LIP_TOP), p(HINGE_W / 2, LIP_TOP), p(HINGE_W / 2, HINGE_TOP),
             p(HEAD_W / 2, HINGE_TOP), p(HEAD_W / 2, HEAD_TOP), p(-HEAD_W / 2, HEAD_TOP), p(-HEAD_W / 2, HINGE_TOP),
             p(-HINGE_W / 2, HINGE_TOP), p(-HINGE_W / 2, LIP_TOP), p(-LIP_W / 2, LIP_TOP), tip_l]
    arc_r = geo.addCircleArc(low, centre, tip_r)
    lines = [geo.addLine(a, b) for a, b in zip(chain[:-1], chain[1:])]
    arc_l = geo.addCircleArc(tip_l, centre, low)
    surface = geo.addPlaneSurface([geo.addCurveLoop([arc_r] + lines + [arc_l])])
    geo.synchronize()
    gmsh.model.addPhysicalGroup(1, [arc_l, arc_r, lines[0], lines[-1]], name="contact")   # tip and flanks
    gmsh.model.addPhysicalGroup(1, [lines[5]], name="anchor")                              # the head's top
    gmsh.model.addPhysicalGroup(2, [surface], name="body")
    size_field(gmsh, f"Min({h_far}, {h_contact} + 0.1 * Sqrt(x*x + y*y))")               # fine at the tip
    generate(gmsh, 2)
    config = {"geometry": {"element_size_contact": h_contact * 1e-3}, **(run or RUN)}
    return finish(gmsh, Path(out), "wiper_lip", config, gui)


if __name__ == "__main__":
    main(__doc__, build, SIZES, QUICK, RUN, QUICK_RUN)
