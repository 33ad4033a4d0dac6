"""The quick demo's kymograph on the built-in half-disk, on that mesh written by meshio and read
back, on that mesh with its interior nodes perturbed, and on the gmsh-made half-disk of the same
density (examples/parts/half_disk.py at 0.2 mm): the run-to-run noise of the front count, the
front-crossing frequency and the median front speed, and whether the gmsh mesh's values lie in it
(docs/own-sample.md, section 8).

    NUMBA_NUM_THREADS=1 python benchmarks/demo_mesh_noise.py -o noise [--seeds 8] [--mesh-seeds 4]
    NUMBA_NUM_THREADS=1 python benchmarks/demo_mesh_noise.py -o noise-full --full [--cases builtin,gmsh]

``--full`` does the same for ``detachwave demo`` itself (0.1 mm at the contact, its full loading)
and the gmsh half-disk at 0.1 mm; ``--h-contact H`` sets every case's element size at the
contact (m; the gmsh part is meshed at it too), ``--gmsh-grading G`` the gmsh part's growth of
the element size away from the arc (mm per mm, default 0.15); ``--cases`` runs a comma-separated subset (``builtin``, ``msh``,
``inp``, ``perturb``, ``perturbmesh``, ``gmsh``), so that two processes can share the cases, each
appending to the folder's rows.jsonl; ``--summary`` only prints the comparison of the rows there.

Cases (each a run folder under the output folder, analysed as `detachwave demo --quick` is):

    builtin        the quick demo (geometry.kind = "half_disk", 0.2 mm at the contact)
    msh, inp       its mesh written by meshio (gmsh 2.2 with physical groups; Abaqus *NSET) and
                   imported (kind = "mesh"): expected bit for bit the built-in run
    perturb S      its mesh with every interior node (not on the contact arc or the anchored
                   diameter) moved by a uniform random vector of up to 1e-9 R = 2e-11 m (seed S):
                   round-off-level perturbations, the run-to-run noise
    perturbmesh S  the same with up to 1 % of the contact element size (2 um): a slightly
                   different mesh of the same density
    gmsh           examples/parts/half_disk.py at h_contact 0.2 mm, h_far 1 mm, fine zone 24 mm
                   (the quick demo's sizes), the demo's quick loading

Prints one line per case (forward fronts, crossing frequency at x = 0 with its uncertainty and
the number of crossings, median front speed) and whether the msh/inp runs are bit-identical to
the built-in one; rows.jsonl in the output folder holds the same.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

PARTS = Path(__file__).resolve().parents[1] / "examples" / "parts"


def run_case(out: Path, case: str, seed: int = 0, quick: bool = True, h_contact: float | None = None,
             grading: float = 0.15) -> dict:
    import meshio

    import detachwave as dw
    from detachwave.mesh import importer as I
    from detachwave.mesh.body import build_mesh
    from detachwave.run.demo import demo_base
    from detachwave.run.procedure import simulate

    base = demo_base(quick=quick)
    builtin = dw.load_config(base=base, overrides=[f"geometry.element_size_contact={h_contact}"]
                             if h_contact else ())
    mesh = build_mesh(builtin.geometry)
    as_mesh = ['geometry.kind="mesh"', f"geometry.element_size_contact={builtin.geometry.element_size_contact}"]
    run = out / (case + (str(seed) if case.startswith("perturb") else ""))
    if case == "builtin":
        simulate(builtin, run, progress=False, overwrite=True)
    elif case in ("msh", "inp"):
        path = out / f"demo.{case}"
        if case == "msh":
            meshio.write(path, I.to_meshio_groups(mesh), file_format="gmsh22", binary=False)
        else:
            meshio.write(path, I.to_meshio(mesh))
        simulate(dw.load_config(base=base, overrides=as_mesh + [f'geometry.mesh_file="{path}"']), run,
                 progress=False, overwrite=True)
    elif case in ("perturb", "perturbmesh"):
        rng = np.random.default_rng(seed)
        interior = np.ones(mesh.n_nodes, bool)
        interior[mesh.boundary("bottom")] = interior[mesh.boundary("top")] = False
        m = I.to_meshio(mesh)
        scale = 1e-9 * builtin.geometry.radius if case == "perturb" else 0.01 * builtin.geometry.element_size_contact
        m.points[interior] += scale * rng.uniform(-1.0, 1.0, (int(interior.sum()), 2))
        simulate(dw.load_config(base=base, overrides=as_mesh + ['geometry.mesh_file="in-memory"']), run,
                 progress=False, overwrite=True, mesh=m)
    elif case == "gmsh":
        sys.path.insert(0, str(PARTS))
        import half_disk
        h = builtin.geometry.element_size_contact * 1e3                  # mm: the demo's own sizes
        msh, _ = half_disk.build(out / "gmsh_part", h, builtin.geometry.element_size_far * 1e3,
                                 builtin.geometry.fine_zone_width * 1e3, grading=grading)
        simulate(dw.load_config(base=base, overrides=as_mesh + [f'geometry.mesh_file="{msh}"',
                                                                'geometry.mesh_units="mm"']),
                 run, progress=False, overwrite=True)
    else:
        raise ValueError(case)
    s = json.loads((run / "summary.json").read_text())
    fw = s["fronts_by_kind"]["forward"]
    return {"case": run.name, "forward_fronts": fw["count"],
            "crossing_frequency": s["frequency"]["forward_front_frequency"],
            "crossing_uncertainty": s["frequency"]["forward_front_uncertainty"],
            "crossings": s["frequency"]["forward_front_crossings"],
            "median_speed": fw["speed_mean"]["median"], "folder": str(run)}


def bit_identical(a: Path, b: Path) -> list[str]:
    """The result variables (all but wall_time) that differ between two run folders."""
    import xarray as xr
    x, y = xr.open_dataset(a / "result.nc"), xr.open_dataset(b / "result.nc")
    return [k for k in x.data_vars if k != "wall_time"
            and not np.array_equal(x[k].values, y[k].values, equal_nan=x[k].dtype.kind == "f")]


def summarize(out: Path) -> None:
    """Print the bit-for-bit check of the round trips and where the gmsh run lies in the noise."""
    rows = {}
    for line in (out / "rows.jsonl").read_text().splitlines():
        r = json.loads(line)
        rows[r["case"]] = r                                    # the last row of a case wins
    for fmt in ("msh", "inp"):
        if fmt in rows and "builtin" in rows:
            differ = bit_identical(out / "builtin", out / fmt)
            print(f"{fmt} round trip: " + ("bit-identical to the built-in run" if not differ else f"differs in {differ}"))
    noise = [r for c, r in rows.items() if c == "builtin" or c.startswith("perturb") and not c.startswith("perturbmesh")]
    mesh = [r for c, r in rows.items() if c.startswith("perturbmesh")]
    if "gmsh" not in rows or not noise:
        return
    g = rows["gmsh"]
    for key in ("forward_fronts", "crossing_frequency", "median_speed"):
        v = [r[key] for r in noise]
        line = (f"{key}: round-off noise {min(v):.6g} .. {max(v):.6g} ({len(v)} runs); gmsh {g[key]:.6g} "
                + ("inside" if min(v) <= g[key] <= max(v) else "outside"))
        if mesh:
            w = [r[key] for r in mesh]
            line += f"; 1 % of h meshes {min(w):.6g} .. {max(w):.6g}"
        print(line)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", "--out", type=Path, default=Path("demo-mesh-noise"))
    ap.add_argument("--seeds", type=int, default=8, help="round-off perturbations (1e-9 R)")
    ap.add_argument("--mesh-seeds", type=int, default=4, help="mesh perturbations (1 %% of h)")
    ap.add_argument("--full", action="store_true", help="detachwave demo (0.1 mm) instead of demo --quick")
    ap.add_argument("--cases", default="builtin,msh,inp,perturb,perturbmesh,gmsh",
                    help="comma-separated subset of the cases")
    ap.add_argument("--first-seed", type=int, default=1, help="first seed of the perturbations")
    ap.add_argument("--summary", action="store_true", help="only print the comparison of rows.jsonl")
    ap.add_argument("--gmsh-grading", type=float, default=0.15,
                    help="the gmsh part's size growth away from the arc, mm per mm (half_disk.py --grading)")
    ap.add_argument("--h-contact", type=float, default=None,
                    help="element size at the contact in m for every case (default: the demo's)")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    if a.summary:
        summarize(a.out)
        return
    chosen = a.cases.split(",")
    seeds = range(a.first_seed, a.first_seed + a.seeds)
    mesh_seeds = range(a.first_seed, a.first_seed + a.mesh_seeds)
    cases = ([(c, 0) for c in ("builtin", "msh", "inp") if c in chosen]
             + [("perturb", s) for s in seeds if "perturb" in chosen]
             + [("perturbmesh", s) for s in mesh_seeds if "perturbmesh" in chosen]
             + [("gmsh", 0)] * ("gmsh" in chosen))
    for case, seed in cases:
        r = run_case(a.out, case, seed, quick=not a.full, h_contact=a.h_contact, grading=a.gmsh_grading)
        with open(a.out / "rows.jsonl", "a") as f:
            f.write(json.dumps(r) + "\n")
        print(f"{r['case']:14s} forward fronts {r['forward_fronts']:3d}   crossings {r['crossing_frequency']:7.1f} "
              f"+- {r['crossing_uncertainty']:5.0f} Hz ({r['crossings']})   median speed {r['median_speed']:.2f} m/s",
              flush=True)
    summarize(a.out)


if __name__ == "__main__":
    main()
