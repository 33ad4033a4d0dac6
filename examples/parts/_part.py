"""What the example parts share: the command line, gmsh's quad settings, the check that the mesh
is all quads (or hexes), and the detachwave config written next to the mesh.

Each part script (half_disk.py, tread_block.py, wiper_lip.py) builds its geometry with gmsh's
Python API in millimetres, names the physical groups ``contact`` (the surface that may touch the
substrate), ``anchor`` (the face driven by the indentation) and ``body``, writes ``<part>.msh``
and ``<part>.toml`` (``geometry.kind = "mesh"``, ``mesh_units = "mm"``) into the output folder::

    python examples/parts/half_disk.py -o parts/half_disk [--quick]
    detachwave run parts/half_disk/half_disk.toml -o parts/half_disk/run
    detachwave analyze parts/half_disk/run/result.nc -o parts/half_disk/analysis
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

try:
    import tomli_w
except ImportError:                       # pragma: no cover - tomli_w is a detachwave dependency
    tomli_w = None


def options(description: str, three_d: bool = False, **sizes: float) -> argparse.Namespace:
    """The scripts' command line; ``sizes`` (mm) become options such as ``--h-contact``."""
    p = argparse.ArgumentParser(description=description)
    for key, value in sizes.items():
        unit = "mm per mm" if key == "grading" else "mm"
        p.add_argument("--" + key.replace("_", "-"), type=float, default=None,
                       help=f"{unit} (default {value}, coarser with --quick)")
    p.add_argument("-o", "--out", default=".", help="folder for the .msh and the .toml (created)")
    p.add_argument("--quick", action="store_true", help="coarse mesh and a short run (tests, CI)")
    p.add_argument("--gui", action="store_true", help="show the mesh in gmsh's window")
    if three_d:
        p.add_argument("--3d", dest="three_d", action="store_true", help="the 3D (hexahedral) variant")
    return p.parse_args()


def start(name: str):
    """gmsh initialised, silent, for a new model; the linear quad settings every part uses."""
    import gmsh

    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add(name)
    gmsh.option.setNumber("Mesh.RecombineAll", 1)          # quads, not triangles
    gmsh.option.setNumber("Mesh.Algorithm", 6)             # frontal-Delaunay, then recombined: here it gave
    #                                                        better quads than 8 (frontal-Delaunay for quads)
    #                                                        at re-entrant corners and size transitions
    gmsh.option.setNumber("Mesh.RecombinationAlgorithm", 1)  # blossom
    gmsh.option.setNumber("Mesh.ElementOrder", 1)          # linear (Q4 / H8)
    gmsh.option.setNumber("Mesh.Smoothing", 10)            # Laplacian smoothing passes
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    return gmsh


def generate(gmsh, dim: int = 2) -> None:
    """Mesh, and if the recombination left triangles, mesh again with the all-quad subdivision
    (which halves the element size: the sizes are doubled first)."""
    gmsh.model.mesh.generate(dim)
    types = set(gmsh.model.mesh.getElementTypes(dim))
    if types - {3, 5}:                                     # 3: 4-node quad, 5: 8-node hexahedron
        gmsh.model.mesh.clear()
        gmsh.option.setNumber("Mesh.MeshSizeFactor", 2.0)
        gmsh.option.setNumber("Mesh.SubdivisionAlgorithm", 1 if dim == 2 else 2)
        gmsh.model.mesh.generate(dim)
    left = set(gmsh.model.mesh.getElementTypes(dim)) - {3, 5}
    if left:
        raise RuntimeError(f"gmsh left elements of types {sorted(left)} (not quads/hexes)")


def finish(gmsh, out: Path, name: str, config: dict, gui: bool = False) -> tuple[Path, Path]:
    """Write ``out/name.msh`` (gmsh 4.1) and ``out/name.toml``; return their paths."""
    out.mkdir(parents=True, exist_ok=True)
    msh, toml = out / f"{name}.msh", out / f"{name}.toml"
    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    gmsh.write(str(msh))
    if gui and "-nopopup" not in sys.argv:
        gmsh.fltk.run()
    gmsh.finalize()
    geometry = {"kind": "mesh", "mesh_file": msh.name, "mesh_units": "mm"}
    config = {**config, "geometry": {**geometry, **config.get("geometry", {})}}
    script = Path(sys.argv[0]).name if sys.argv and sys.argv[0].endswith(".py") else "examples/parts"
    toml.write_text(f"# {name}: written by {script} (gmsh {gmsh_version()})\n" + tomli_w.dumps(config))
    return msh, toml


def gmsh_version() -> str:
    import gmsh

    return getattr(gmsh, "__version__", "?")


def size_field(gmsh, expression: str) -> None:
    """The element size (mm) everywhere from one MathEval expression of x, y (z)."""
    f = gmsh.model.mesh.field.add("MathEval")
    gmsh.model.mesh.field.setString(f, "F", expression)
    gmsh.model.mesh.field.setAsBackgroundMesh(f)


def main(doc: str, build, sizes: dict, quick: dict, run: dict | None, quick_run: dict,
         three_d: bool = False) -> None:
    """The command line every part script shares: the sizes (mm) given, or the part's defaults
    (``quick`` with --quick), the run settings ``quick_run`` with --quick else ``run``."""
    args = options(doc.splitlines()[0], three_d=three_d, **sizes)
    chosen = {k: getattr(args, k) if getattr(args, k) is not None else (quick if args.quick else sizes)[k]
              for k in sizes}
    extra = {"three_d": args.three_d} if three_d else {}
    msh, toml = build(Path(args.out), **chosen, run=quick_run if args.quick else run, gui=args.gui, **extra)
    print(f"wrote {msh} and {toml}")
