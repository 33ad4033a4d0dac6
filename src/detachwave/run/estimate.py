"""What a run will cost, from its config alone, before the mesh is built.

:func:`estimate` gives the element and node counts, the time step and step count, the peak memory
and the expected wall time of a config; :func:`check_fits` refuses (UserInputError) a run whose
estimated memory exceeds this machine's available memory, naming the estimate and what to change;
``detachwave run --dry-run`` prints it and the sweep's ``--dry-run`` sums it over the points.

Element counts come from the mesh generators' own size functions (:func:`graded_sizes`,
:func:`_symmetric_columns`, :func:`arc_angles`, :func:`_ring_inner` of :mod:`detachwave.mesh.generate`,
:func:`_sphere_patches` of :mod:`detachwave.mesh.generate3d`), evaluated along one line per
direction: the count of a 54 M element mesh costs a few 1D arrays, and it equals the built mesh's
for every kind with a rule here (full half-disk and hemisphere, their caps, blocks; see
tests/run/test_estimate.py). A geometry kind without such a rule here is estimated by building its real
mesh when its area (volume) bound is small, else by building it with every element size scaled up
and refining each coarse element by the local sizes the grading gives (:func:`_refined_count`),
and as a last resort from its area (volume) at the geometric mean element size. An imported mesh
(``geometry.kind = "mesh"``) is read (:func:`detachwave.mesh.importer.from_geometry`, as the run
reads it): its element and node counts are the file's, and its time step is that of its real
shortest characteristic length (the model's, as the run's stable step).

Constants (measured, see there):

* throughput, one core: 40e6 Q4 element-cycles/s (``detachwave bench``, benchmarks/bench_q4.py:
  44 M at 40k elements with the SIMD-block kernels, the docstring of
  :func:`detachwave.run.procedure.set_threads`) and 10e6 H8 element-cycles/s (benchmarks/bench_h8.py, 9.4-10.5 M
  at 50k-800k elements, docs/3d.md);
* memory: the peak traced by tracemalloc while :func:`detachwave.run.procedure.build` makes the
  setup (mesh, model, integrator and its block buffers): 600 B per Q4 element (9.8k and 31k
  elements) and 1900 B per H8 element (108k elements), plus 25 % for the recorder and frame
  sampling and a fixed 550 MB for Python, NumPy, numba and the kernels' compilation. Against the
  peak resident memory of whole ``detachwave run`` processes (``/usr/bin/time``, kernels compiled
  in the run): 644 MB measured for 140,614 Q4 elements (estimate 655 MB), 810 MB for 540,864 Q4
  (954 MB), 760 MB for 147,556 H8 (899 MB): on the safe side by up to ~20 %;
* time step: ``safety * 0.8 * (h / sqrt 2) / c_p * (sqrt(1 + xi^2) - xi)`` with
  ``xi = bulk_viscosity_linear + mesh_damping_ratio + kelvin_voigt_time c_p / L``, the stable-step formula of
  :class:`~detachwave.model.StableStep` for a square element of side ``h`` (characteristic length
  area / diagonal); the factor 0.78 is the measured ratio for the mapped elements under the arc
  (0.76-0.80 on half-disks of 5k-38k elements; 3D hemisphere: 0.71; blocks: 1). Penalty contact and load control (which repeats
  the indentation) make the true cost larger.
"""
from __future__ import annotations

import inspect
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from detachwave.config.schema import Config
from detachwave.errors import UserInputError

Q4_RATE = 40e6              # element-cycles/s, one core (see the module docstring)
H8_RATE = 10e6
BYTES_PER_ELEMENT = {2: 600.0, 3: 1900.0}
RUN_MARGIN = 1.25           # recorder, frame sampling, temporaries during the run
FIXED_BYTES = 550e6         # interpreter, NumPy, numba and the kernels' compilation
STEP_SHAPE_FACTOR = {2: 0.78, 3: 0.71}   # curved bodies (measured, module docstring); blocks: 1
BUILD_LIMIT = 300_000       # an unknown kind whose element bound is below this is built to count it
HOPELESS = 1e11             # element bound (measure / h^dim) above which only the area estimate is made


@dataclass(frozen=True)
class Estimate:
    """The cost of one run (SI units: s, bytes)."""

    dimension: int
    n_elements: int
    n_nodes: int
    time_step: float            # s
    n_steps: int
    memory_bytes: float         # peak resident memory of the run process
    wall_time: float            # s, one core at the measured throughput
    method: str                 # how the counts were found

    def as_dict(self) -> dict:
        return asdict(self)

    def lines(self) -> list[str]:
        """Human-readable lines (for ``--dry-run``)."""
        elem = "H8" if self.dimension == 3 else "Q4"
        return [f"mesh: {self.n_elements:,} {elem} elements, {self.n_nodes:,} nodes ({self.method})",
                f"time step: {self.time_step * 1e9:.3g} ns, {self.n_steps:,} steps",
                f"memory: {format_bytes(self.memory_bytes)} (peak, estimated)",
                f"wall time: {format_seconds(self.wall_time)} on one core at "
                f"{(H8_RATE if self.dimension == 3 else Q4_RATE) / 1e6:.0f} M element-cycles/s"]


def format_bytes(n: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n / 1e3:.3g} kB"


def format_seconds(s: float) -> str:
    if s < 120:
        return f"{s:.3g} s"
    if s < 7200:
        return f"{s / 60:.3g} min"
    if s < 172800:
        return f"{s / 3600:.3g} h"
    return f"{s / 86400:.3g} days"


# ---- element and node counts -------------------------------------------------------------------

def _cap_counts(g) -> tuple[int, int]:
    """The 2D cap (and its vertical free sides): columns x rows, as generate.half_disk(_cap) makes them."""
    from detachwave.mesh import generate
    x = generate._symmetric_columns(g.width / 2, g.fine_zone_width / 2, g.element_size_contact,
                                    g.element_size_far, g.grading)
    ny = generate.graded_sizes(g.height, g.element_size_contact, g.element_size_far, g.grading).size
    nx = x.size - 1
    return nx * ny, (nx + 1) * (ny + 1)


def _block_counts(g, dim: int) -> tuple[int, int]:
    h = g.element_size_contact
    sides = (g.width, g.height) if dim == 2 else (g.width, g.depth, g.height)
    n = [max(1, int(round(s / h))) for s in sides]
    return int(np.prod(n)), int(np.prod([k + 1 for k in n]))


def _hemisphere_counts(g) -> tuple[int, int]:
    """The hemisphere's O-grid (generate3d.hemisphere): core n_c x n_c, four side blocks n_c x n_r,
    extruded over the graded layers."""
    from detachwave.mesh.generate import graded_sizes
    h, far, growth = g.element_size_contact, g.element_size_far, g.grading
    rim = g.width / 2
    core_half = min(0.5 * (g.fine_zone_width or 0.9 * rim), 0.5 * rim)
    n_c = 2 * max(1, int(round(core_half / h)))
    h_radial = min(far, 0.5 * np.pi * rim / n_c)
    n_r = graded_sizes(rim - core_half, h, h_radial, growth).size
    layers = graded_sizes(g.height, h, far, growth).size
    quads = n_c * n_c + 4 * n_c * n_r
    plane_nodes = (n_c + 1) ** 2 + 4 * n_c * n_r
    return quads * layers, plane_nodes * (layers + 1)


def _default(fn, name: str) -> float:
    return inspect.signature(fn).parameters[name].default


def _full_half_disk_counts(g) -> tuple[int, int]:
    """The full half-disk's O-grid (generate.half_disk): a ring of n_arc - 1 columns of n_r quads
    around a core of (ncx - 1) x (ncy - 1); the arc angles, the core boundary and the radial sizes
    from the generator's own functions (arc_angles, _ring_inner, graded_sizes, RING_RADIAL_CAP)."""
    from detachwave.mesh import generate as G
    R, h, far, growth = g.radius, g.element_size_contact, g.element_size_far, g.grading
    phi = G.arc_angles(R, h, far, g.fine_zone_width, growth)
    arc = np.stack([R * np.sin(phi), R - R * np.cos(phi)], axis=1)
    arc[0], arc[-1] = (-R, R), (R, R)
    inner = G._ring_inner(phi, R, _default(G.half_disk, "core_ratio") * R)
    length = np.linalg.norm(inner - arc, axis=1)
    n_r = G.graded_sizes(np.median(length), h, min(far, G.RING_RADIAL_CAP * h), growth).size
    q = 0.25 * np.pi
    ncx, ncy, n_arc = int(np.sum(np.abs(phi) <= q + 1e-12)), int(np.sum(phi >= q - 1e-12)), phi.size
    elements = (n_arc - 1) * n_r + (ncx - 1) * (ncy - 1)
    nodes = n_arc * (n_r + 1) + ncx * ncy - ncx - 2 * (ncy - 1)
    return elements, nodes


def _full_hemisphere_counts(g) -> tuple[int, int]:
    """The full hemisphere's cube-sphere O-grid (generate3d.hemisphere): five surface patches of
    nb x nb and nb x ns nodes extruded over n_l ring layers, and a core of (nb - 1)^2 (ns - 1) hexes.
    The layer count follows the median ray length, taken over the generator's own patches
    (_sphere_patches) on every k-th arc angle (at most ~100 per patch side)."""
    from detachwave.mesh import generate as G
    from detachwave.mesh import generate3d as G3
    R, h, far, growth = g.radius, g.element_size_contact, g.element_size_far, g.grading
    phi = G.arc_angles(R, h, far, g.fine_zone_width, growth)
    q = 0.25 * np.pi
    nb, ns = int(np.sum(np.abs(phi) <= q + 1e-12)), int(np.sum(phi >= q - 1e-12))
    step = max(1, nb // 100)
    keep = np.zeros(phi.size, bool)
    keep[::step] = True
    keep[[0, -1]] = True
    keep[np.abs(np.abs(phi) - q) <= 1e-12] = True
    surf, inner, _ = G3._sphere_patches(phi[keep], R, _default(G3.hemisphere, "core_ratio") * R)
    surf_nodes, inv = G._merge(surf, 1e-9 * R)                  # the patches share their edges
    first = np.zeros(surf_nodes.shape[0], np.int64)
    first[inv[::-1]] = np.arange(inv.size)[::-1]
    length = np.linalg.norm(inner[first] - surf_nodes, axis=1)
    n_l = G.graded_sizes(np.median(length), h, min(far, G.RING_RADIAL_CAP * h), growth).size + 1
    quads = (nb - 1) ** 2 + 4 * (nb - 1) * (ns - 1)
    n_s = nb * nb + 4 * nb * ns - 4 * nb - 4 * ns + 4
    return quads * (n_l - 1) + (nb - 1) ** 2 * (ns - 1), n_s * n_l + nb * nb * ns - n_s


def _measure_of(g, dim: int) -> float:
    """Area (m^2) or volume (m^3) of the body, for the fallback estimates."""
    kind = g.kind.lower()
    if dim == 2:
        full = ("disk" in kind and "cap" not in kind and kind != "half_disk") or \
            (kind == "half_disk" and _is_full_half_disk(kind))
        return 0.5 * math.pi * g.radius ** 2 if full else g.width * g.height
    if "sphere" in kind:
        cap = kind == "hemisphere" or "cap" in kind
        return math.pi * (g.width / 2) ** 2 * g.height if cap else 2.0 / 3.0 * math.pi * g.radius ** 3
    return g.width * (g.depth or g.width) * g.height


def _takes_width(module: str, name: str) -> bool:
    """Whether the generator ``module.name`` takes the cap's ``width`` (else it meshes the full body)."""
    import importlib
    fn = getattr(importlib.import_module(f"detachwave.mesh.{module}"), name, None)
    return fn is not None and "width" in inspect.signature(fn).parameters


def _is_full_half_disk(kind: str) -> bool:
    return not _takes_width("generate", "half_disk")


def _build_mesh(config: Config, scale: float = 1.0):
    """The real mesh of ``config`` with both element sizes times ``scale``."""
    g = config.geometry
    g2 = g.model_copy(update={"element_size_contact": g.element_size_contact * scale,
                              "element_size_far": g.element_size_far * scale})
    from detachwave.mesh.body import build_mesh
    return build_mesh(g2)


def _build_counts(config: Config, scale: float = 1.0) -> tuple[int, int]:
    mesh = _build_mesh(config, scale)
    return int(mesh.n_elements), int(mesh.n_nodes)


def _refined_count(config: Config, scale: float) -> tuple[float, float]:
    """(elements, nodes) of the mesh of ``config`` from its ``scale`` x coarser version: each
    coarse element's edge lengths L_i (its two (three) parametric directions) are mapped to the
    fine mesh's local sizes by the geometric grading both follow (a size h_s + (g - 1) d at
    distance d from the fine zone, capped at h_far): h_i = clip(L_i - (scale - 1) h_c, h_c, h_far)
    for scale h_c < L_i < scale h_far, and h_i = L_i / scale outside (the uniform zones, and
    elements thinner or coarser than nominal, scale similarly); the element holds prod(L_i / h_i)
    fine elements."""
    g = config.geometry
    mesh = _build_mesh(config, scale)
    x, e = mesh.nodes, mesh.elements
    pairs = ((0, 1), (1, 2)) if mesh.dim == 2 else ((0, 1), (1, 2), (0, 4))
    h_c, h_far = g.element_size_contact, g.element_size_far
    factor = np.ones(e.shape[0])
    for a, b in pairs:
        length = np.linalg.norm(x[e[:, b]] - x[e[:, a]], axis=1)
        fine = np.where((length <= scale * h_c) | (length >= scale * h_far), length / scale,
                        np.clip(length - (scale - 1.0) * h_c, h_c, h_far))
        factor *= np.maximum(length / fine, 1.0)
    n_el = float(factor.sum())
    return n_el, n_el * mesh.n_nodes / mesh.n_elements


def _imported(config: Config):
    """The imported body of a ``kind = "mesh"`` config (read once per file, units and sets)."""
    import warnings

    from detachwave.mesh.importer import from_geometry
    g = config.geometry
    path = Path(g.mesh_file)
    key = (str(path), path.stat().st_mtime_ns if path.exists() else 0, g.mesh_units,
           tuple(sorted(g.mesh_sets.items())))
    if _IMPORTED.get("key") != key:
        with warnings.catch_warnings():          # the run itself warns about element_size_contact
            warnings.simplefilter("ignore")
            _IMPORTED.update(key=key, value=from_geometry(g))
    return _IMPORTED["value"]


_IMPORTED: dict = {}


def mesh_counts(config: Config) -> tuple[int, int, str]:
    """(elements, nodes, method) of the mesh ``config`` asks for, without building it when large
    (an imported mesh: the file's counts)."""
    g = config.geometry
    if g.kind == "mesh":
        mesh = _imported(config).mesh
        return int(mesh.n_elements), int(mesh.n_nodes), "the imported mesh"
    dim = g.dimension
    if g.subdivide > 1:                 # the mesher's mesh, split: n^dim children per element
        n = g.subdivide
        n_el, n_nodes, method = mesh_counts(config.model_copy(update={"geometry": g.unsplit()}))
        return n_el * n ** dim, n_nodes * n ** dim, f"{method}, split {n} x per edge"
    rules = {"block": lambda: _block_counts(g, dim), "half_disk_cap": lambda: _cap_counts(g),
             "hemisphere_cap": lambda: _hemisphere_counts(g)}
    # 'half_disk' / 'hemisphere' were the caps and become the full bodies: the cap rule only while
    # the generator still takes the cap's width and height
    try:
        if g.kind == "half_disk":
            rules["half_disk"] = (lambda: _cap_counts(g)) if _takes_width("generate", "half_disk") else \
                (lambda: _full_half_disk_counts(g))
        if g.kind == "hemisphere":
            rules["hemisphere"] = (lambda: _hemisphere_counts(g)) if _takes_width("generate3d", "hemisphere") \
                else (lambda: _full_hemisphere_counts(g))
    except (TypeError, ValueError, ImportError):
        pass
    h, far = g.element_size_contact, g.element_size_far
    measure = _measure_of(g, dim)
    bound = measure / h ** dim
    if bound > HOPELESS:               # far beyond any machine: the area (volume) says enough
        n_el = measure / (h * far) ** (dim / 2)
        return int(n_el), int(n_el), f"the {'area' if dim == 2 else 'volume'}"
    if g.kind in rules:
        try:
            with np.errstate(all="ignore"):          # the generators' size loops may overflow harmlessly
                n_el, n_nodes = rules[g.kind]()
            return n_el, n_nodes, "the generator's grading"
        except Exception:  # noqa: BLE001  (a generator changed under us: use the fallbacks)
            pass
    try:
        if bound <= BUILD_LIMIT:
            n_el, n_nodes = _build_counts(config)
            return n_el, n_nodes, "the built mesh"
        scale = (bound / BUILD_LIMIT) ** (1.0 / dim)
        n_el, n_nodes = _refined_count(config, scale)
        return int(n_el), int(n_nodes), f"a mesh {scale:.3g} x coarser, refined by its local sizes"
    except Exception:  # noqa: BLE001  (unknown kind or generator error: the area estimate)
        n_el = measure / (h * far) ** (dim / 2)
        return int(n_el), int(n_el * (1.0 if dim == 2 else 1.1)), f"the {'area' if dim == 2 else 'volume'}"


# ---- the estimate -------------------------------------------------------------------------------

def time_step_of(config: Config) -> float:
    """Estimated time step (s): see the module docstring."""
    from detachwave.material import material_from_config
    sv, g = config.solver, config.geometry
    material = material_from_config(config.material)     # any law: its small-strain c_p
    c_p = material.speeds.longitudinal
    if g.kind == "mesh":          # the imported mesh's shortest characteristic length
        from detachwave.model import build_model
        length = float(build_model(_imported(config).mesh, material).length.min())
    else:
        dim = g.dimension
        shape = 1.0 if g.kind == "block" else STEP_SHAPE_FACTOR[dim]
        length = shape * g.element_size_contact / math.sqrt(dim)
    xi = sv.bulk_viscosity_linear + sv.mesh_damping_ratio + config.material.kelvin_voigt_time * c_p / length
    stable = length / c_p * (math.sqrt(1 + xi * xi) - xi)
    if sv.time_step > 0:
        return sv.time_step
    return sv.safety_factor * stable


def estimate(config: Config) -> Estimate:
    """The cost of running ``config`` (see :class:`Estimate` and the module docstring)."""
    from detachwave.run.setup import schedule_of
    dim = config.geometry.dimension
    n_el, n_nodes, method = mesh_counts(config)
    dt = time_step_of(config)
    n_steps = int(math.ceil(schedule_of(config).end / dt))
    memory = FIXED_BYTES + RUN_MARGIN * BYTES_PER_ELEMENT[dim] * n_el
    rate = H8_RATE if dim == 3 else Q4_RATE
    threads = max(1, config.solver.threads)
    wall = n_el * n_steps / (rate * (1.0 if threads == 1 else 0.75 * threads))
    return Estimate(dim, int(n_el), int(n_nodes), dt, n_steps, memory, wall, method)


def available_memory() -> float:
    """Bytes this process may still use: psutil's ``available``, else /proc/meminfo MemAvailable,
    capped by an address-space limit (ulimit -v) when one is set."""
    avail = None
    try:
        import psutil
        avail = float(psutil.virtual_memory().available)
    except Exception:  # noqa: BLE001
        try:
            with open("/proc/meminfo") as f:
                for line in f:
                    if line.startswith("MemAvailable:"):
                        avail = float(line.split()[1]) * 1024
        except OSError:
            pass
    try:
        import resource
        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft not in (resource.RLIM_INFINITY, -1) and soft > 0:
            avail = min(avail or float("inf"), float(soft))
    except (ImportError, ValueError, OSError):
        pass
    override = os.environ.get("DETACHWAVE_MEMORY_LIMIT")   # bytes; for tests and shared machines
    if override:
        try:
            avail = min(avail or float("inf"), float(override))
        except ValueError:
            pass
    return float("inf") if avail is None else avail


def check_fits(config: Config, est: Estimate | None = None) -> Estimate:
    """Refuse (UserInputError) a run whose estimated memory exceeds the available memory."""
    est = est or estimate(config)
    avail = available_memory()
    if est.memory_bytes > avail:
        g = config.geometry
        factor = (est.memory_bytes / (0.8 * avail)) ** (1.0 / est.dimension)
        raise UserInputError(
            f"this run would not fit in memory: geometry.element_size_contact = {g.element_size_contact} m and "
            f"element_size_far = {g.element_size_far} m give about {est.n_elements:,} elements, "
            f"{format_bytes(est.memory_bytes)} of memory against {format_bytes(avail)} available here "
            f"({est.n_steps:,} steps, about {format_seconds(est.wall_time)} on one core); make the element "
            f"sizes about {factor:.2g} x larger (or shrink {_extent_keys(g)}), "
            f"and check the cost first with `detachwave run CONFIG --dry-run`")
    return est


def _extent_keys(g) -> str:
    """The keys that set the body's size for this geometry kind (for the refusal's advice)."""
    try:
        full = (g.kind == "half_disk" and not _takes_width("generate", "half_disk")) or \
            (g.kind == "hemisphere" and not _takes_width("generate3d", "hemisphere"))
    except (ImportError, TypeError, ValueError):
        full = False
    return "geometry.radius or fine_zone_width" if full else "geometry.width / height / fine_zone_width"


def total(estimates: list[Estimate]) -> dict:
    """Sums over a sweep's points: elements, steps, element-cycles, wall time; the largest memory."""
    return {"points": len(estimates),
            "element_cycles": float(sum(e.n_elements * e.n_steps for e in estimates)),
            "wall_time": float(sum(e.wall_time for e in estimates)),
            "max_memory_bytes": float(max((e.memory_bytes for e in estimates), default=0.0)),
            "largest_mesh": int(max((e.n_elements for e in estimates), default=0))}
