"""Typed, frozen configuration. Built once at the edge by :mod:`detachwave.config.load`; nothing
below this package reads a parameter by string.

The defaults a run starts from are those of ``defaults.toml`` (the file users read, with units);
the field defaults here are the same values, for ``Config()`` and sections built in code, and
tests/test_config_defaults.py fails on any key where the two differ: change both together."""
from __future__ import annotations

from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, model_validator


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Geometry(_Section):
    kind: Literal["half_disk", "hemisphere", "half_disk_cap", "hemisphere_cap", "block", "mesh"] = "half_disk"
    radius: float = Field(0.020, gt=0)
    width: float = Field(0.024, gt=0)
    height: float = Field(0.009, gt=0)
    depth: float = Field(0.0, ge=0)
    element_size_contact: float = Field(1e-4, gt=0)
    element_size_far: float = Field(1e-3, gt=0)
    fine_zone_width: float = Field(0.024, ge=0)
    grading: float = Field(1.15, gt=1.0, le=2.0)
    subdivide: int = Field(1, ge=1, le=64)        # parts per element edge of a nested refinement (mesh/subdivide.py)
    # kind = "mesh": a user's mesh read through meshio (mesh/importer.py, docs/own-sample.md)
    mesh_file: str = ""                                    # path (relative: from the config file's folder)
    mesh_units: Literal["m", "mm", "um"] = "m"             # unit of the file's coordinates
    mesh_sets: dict[str, str] = Field(default_factory=dict)    # role -> the file's set name

    @property
    def dimension(self) -> int:
        """2 for half_disk(_cap) and a block with depth 0, 3 for hemisphere(_cap) and a block with depth > 0;
        for kind = "mesh" the dimension of the file's elements (it reads the file)."""
        if self.kind == "mesh":
            from detachwave.mesh.importer import file_dimension
            return file_dimension(self.mesh_file)
        return 3 if self.kind in ("hemisphere", "hemisphere_cap") or (self.kind == "block" and self.depth > 0) else 2

    def unsplit(self) -> "Geometry":
        """The geometry the mesher builds before ``subdivide`` splits it: both element sizes
        times ``subdivide``, and ``subdivide = 1`` (itself when it is not split)."""
        if self.subdivide == 1:
            return self
        return self.model_copy(update={"element_size_contact": self.element_size_contact * self.subdivide,
                                       "element_size_far": self.element_size_far * self.subdivide, "subdivide": 1})

    @property
    def full_body(self) -> bool:
        """True for the paper's full bodies (half_disk, hemisphere), which ignore width and height."""
        return self.kind in ("half_disk", "hemisphere")

    @model_validator(mode="after")
    def _check(self):
        if self.kind == "mesh":          # the file sets the sizes: element_size_far, width, height... are unused
            from detachwave.mesh.importer import ROLES
            if self.subdivide != 1:
                raise ValueError(f"geometry.subdivide = {self.subdivide} refines the built-in bodies only; for "
                                 "geometry.kind = 'mesh' refine the file itself (in gmsh: Mesh > Refine by "
                                 "splitting, or `gmsh -refine`) and leave subdivide at 1")
            if not self.mesh_file:
                raise ValueError("geometry.kind = 'mesh' needs geometry.mesh_file, the path of a mesh file "
                                 "(gmsh .msh, Abaqus .inp, VTK .vtu or any format meshio reads)")
            unknown = [r for r in self.mesh_sets if r not in ROLES]
            if unknown:
                raise ValueError(f"mesh_sets has unknown roles {unknown}; allowed: {', '.join(ROLES)}, each "
                                 "mapped to a set name of the mesh file, e.g. {contact = \"bottom\", anchor = \"top\"}")
            return self
        if self.element_size_far < self.element_size_contact:
            raise ValueError(f"element_size_far ({self.element_size_far}) must be >= "
                             f"element_size_contact ({self.element_size_contact})")
        base = self.unsplit().element_size_contact                  # the size the mesher builds before splitting
        split = (f" x subdivide {self.subdivide} = {base:g} m, the size of the mesh that is split,"
                 if self.subdivide > 1 else "")
        if self.full_body:
            # the full half-disk / hemisphere: width and height are ignored (they size the caps and the block)
            if base > self.radius / 8:
                raise ValueError(f"element_size_contact = {self.element_size_contact} m{split} is larger than radius/8 "
                                 f"= {self.radius / 8} m for geometry.kind = {self.kind!r}; use a smaller element size"
                                 + (" or a smaller subdivide" if split else ""))
            return self
        smallest = min(self.width, self.height)
        if base > smallest / 2:
            raise ValueError(f"element_size_contact = {self.element_size_contact} m{split} is larger than half the "
                             f"body (width {self.width} m, height {self.height} m); use a smaller element size"
                             + (" or a smaller subdivide" if split else ""))
        if self.kind in ("half_disk_cap", "hemisphere_cap"):
            if self.height >= self.radius:
                raise ValueError(f"height = {self.height} m must be below radius = {self.radius} m "
                                 "(the modelled cap is the lower part of the half-disk)")
            half_chord = (self.radius ** 2 - (self.radius - self.height) ** 2) ** 0.5
            if self.width / 2 > half_chord:
                raise ValueError(f"width/2 = {self.width / 2} m exceeds the chord half-width {half_chord:.4g} m "
                                 f"of the disk at height {self.height} m; reduce width or raise height")
        return self


class Material(_Section):
    # the rubber (material/hyperelastic.py, docs/materials.md): neo_hookean from youngs_modulus (all C's 0,
    # the default) or, with any C given, every law from its Abaqus coefficients (Pa), youngs_modulus unused
    law: Literal["neo_hookean", "mooney_rivlin", "yeoh"] = "neo_hookean"
    c10: float = 0.0
    c01: float = 0.0
    c20: float = 0.0
    c30: float = 0.0
    youngs_modulus: float = Field(1.1e6, gt=0)
    poisson_ratio: Optional[float] = Field(None, gt=-1.0, lt=0.5)
    bulk_to_shear_ratio: Optional[float] = Field(None, gt=0)
    d1: Optional[float] = Field(None, gt=0)
    density: float = Field(1150.0, gt=0)
    # Prony series of the viscoelastic response (kernels/viscoelastic.py, docs/viscoelasticity.md)
    prony_g: list[float] = Field(default_factory=list)      # 1, shear relaxation weights g_i
    prony_tau: list[float] = Field(default_factory=list)    # s, relaxation times tau_i
    prony_k: list[float] = Field(default_factory=list)      # 1, bulk relaxation weights k_i (empty = none)
    # Kelvin-Voigt viscosity of the material, a retardation time (s): not a fraction of the mesh
    kelvin_voigt_time: float = Field(0.0, ge=0, allow_inf_nan=False)

    @model_validator(mode="after")
    def _prony(self):
        g, tau, k = self.prony_g, self.prony_tau, self.prony_k
        if len(g) != len(tau) or (k and len(k) != len(g)):
            raise ValueError(f"prony_g ({len(g)} terms), prony_tau ({len(tau)}) and prony_k ({len(k)}; may be empty) "
                             "must have the same number of terms")
        if any(not x >= 0 for x in g + k) or sum(g) >= 1.0 or sum(k) >= 1.0:
            raise ValueError(f"prony_g = {g} and prony_k = {k} must be >= 0 with sums below 1 "
                             "(the long-term moduli mu (1 - sum g_i), K (1 - sum k_i) must stay positive)")
        if any(not (t > 0 and t < float("inf")) for t in tau):
            raise ValueError(f"prony_tau = {tau} s: every relaxation time must be finite and > 0")
        return self

    @model_validator(mode="after")
    def _one_compressibility(self):
        given = [k for k in ("poisson_ratio", "bulk_to_shear_ratio", "d1") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of poisson_ratio, bulk_to_shear_ratio, d1 (got {given or 'none'})")
        from detachwave.material.hyperelastic import check_config, coefficient_form
        if coefficient_form(self):           # the law from its C's (D1 > 0, mu0 > 0, Drucker stability)
            check_config(self)
            return self
        if self.d1 is not None and 2.0 / self.d1 <= self.youngs_modulus / 9.0:
            raise ValueError(f"d1 = {self.d1} 1/Pa gives K = 2/d1 <= E/9, which has no positive shear modulus")
        return self


class Contact(_Section):
    enforcement: Literal["kinematic", "penalty"] = "kinematic"
    static_friction: float = Field(1.5, ge=0)
    kinetic_friction: float = Field(1.0, ge=0)
    friction_decay: float = Field(0.0, ge=0)
    friction_law: Literal["coulomb", "slip_weakening"] = "coulomb"
    slip_weakening_distance: float = Field(1.0e-4, gt=0)
    normal_stress_regularization: float = Field(0.0, ge=0)
    normal_stress_reference_velocity: float = Field(0.0, ge=0)
    penalty_stiffness: float = Field(0.0, ge=0)
    self_contact: bool = True
    self_contact_stiffness: float = Field(0.0, ge=0)

    @model_validator(mode="after")
    def _mu(self):
        if self.kinetic_friction > self.static_friction:
            raise ValueError(f"kinetic_friction ({self.kinetic_friction}) must not exceed "
                             f"static_friction ({self.static_friction})")
        if self.friction_law == "slip_weakening" and self.friction_decay > 0:
            raise ValueError(f"friction_decay = {self.friction_decay} s/m is the rate law of friction_law = 'coulomb'; "
                             "with friction_law = 'slip_weakening' set friction_decay = 0")
        return self


class Loading(_Section):
    indentation_depth: float = Field(1e-3, ge=0)
    normal_force: float = Field(0.0, ge=0)
    mean_pressure: float = Field(0.0, ge=0)
    indentation_time: float = Field(2e-3, gt=0)
    hold_time: float = Field(1.5e-3, ge=0)
    indentation_damping: float = Field(6000.0, ge=0)
    sliding_velocity: float = 3.0
    ramp_time: float = Field(1e-4, gt=0)
    sliding_time: float = Field(6e-3, ge=0)
    # mode = "pendulum": the sample on a swinging arm (run/pendulum.py, docs/pendulum.md)
    mode: Literal["two_step", "pendulum"] = "two_step"
    arm_length: float = Field(0.63, gt=0)                   # m, pivot to the sample's lowest point
    arm_mass: float = Field(50.0, ge=0)                     # kg (2D: kg per metre of depth)
    arm_inertia: float = Field(0.0, ge=0)                   # kg m^2 (2D: per metre of depth); 0 = arm_mass L^2/3
    arm_center_of_mass: float = Field(0.0, ge=0)            # m from the pivot; 0 = arm_length / 2
    gravity: float = Field(9.81, ge=0)                      # m/s^2
    pendulum_interference: float = 1.0e-4                   # m, the arc's lowest point below first touch
    pendulum_speed: float = Field(3.0, ge=0)                # m/s, free speed of the lowest point at the bottom
    pendulum_release_angle: float = Field(0.0, ge=0, lt=3.14159)   # rad, released at rest instead; 0 = off
    pendulum_start_gap: float = Field(5.0e-5, gt=0)         # m, clearance at the start
    pendulum_start_angle: float = Field(0.0, ge=0, lt=3.14159)     # rad, start at minus this; 0 = from the gap
    pendulum_time: float = Field(0.0, ge=0)                 # s, duration of the pass; 0 = automatic

    @model_validator(mode="after")
    def _one_target(self):
        if self.normal_force > 0 and self.mean_pressure > 0:
            raise ValueError("give normal_force or mean_pressure, not both")
        if self.mode == "pendulum" and (self.normal_force > 0 or self.mean_pressure > 0):
            raise ValueError("loading.mode = 'pendulum' sets the load by pendulum_interference (m); normal_force "
                             "and mean_pressure are targets of the two-step procedure: set them to 0")
        if self.mode == "pendulum" and self.pendulum_start_angle > 0 and self.pendulum_release_angle > 0 and \
                self.pendulum_start_angle > self.pendulum_release_angle:
            raise ValueError(f"pendulum_start_angle = {self.pendulum_start_angle} rad is beyond the release angle "
                             f"pendulum_release_angle = {self.pendulum_release_angle} rad: the arm never gets there")
        return self


class Solver(_Section):
    safety_factor: float = Field(0.9, gt=0, le=1.0)
    time_step: float = Field(0.0, ge=0)
    force_time_step: bool = False
    adaptive_time_step: bool = True
    bulk_viscosity_linear: float = Field(0.06, ge=0)
    bulk_viscosity_quadratic: float = Field(1.2, ge=0)
    hourglass_stiffness: float = Field(0.05, ge=0)
    mesh_damping_ratio: float = Field(0.2, ge=0, lt=1.0)
    threads: int = Field(0, ge=0)
    energy_error_limit: float = Field(0.5, gt=0)


# the TIR evanescent (intensity) depth d = lambda / (4 pi sqrt(n1^2 sin^2 theta - n2^2)) of the
# default contact measure: lambda = 500 nm, glass n1 = 1.52, air gap n2 = 1, incidence theta = 45 deg
# (above the critical angle asin(1 / 1.52) = 41.1 deg): 101 nm, rounded (docs/friction.md)
TIR_DEPTH = 1.0e-7


class Output(_Section):
    frame_interval: float = Field(1e-6, gt=0)
    kymograph_spacing: float = Field(1e-4, gt=0)
    contact_gap: Optional[float] = Field(TIR_DEPTH, ge=0, description=(
        "m, open contact nodes less than this gap above the substrate count as contact in contact(time, x), "
        "contact_length, contact_area and scratch_contact (an absolute distance, the same at every mesh); "
        "default the TIR evanescent depth; 0 = the raw node status. Alternative: contact_tolerance"))
    contact_tolerance: Optional[float] = Field(None, ge=0, lt=1.0, description=(
        "1, the older, mesh-relative measure (for old configs): gaps below this fraction of "
        "element_size_contact count as contact; give it or contact_gap, not both"))
    evanescent_depth: float = Field(TIR_DEPTH, gt=0, description=(
        "m, depth d of the TIR-rendered brightness(time, x) = exp(-gap / d)"))
    contact_map_interval: float = Field(2.0e-5, ge=0)
    contact_map_spacing: float = Field(2.0e-4, gt=0)
    fields_interval: float = Field(0.0, ge=0)
    checkpoint_interval: float = Field(300.0, ge=0)
    flush_frames: int = Field(200, ge=1)

    @model_validator(mode="before")
    @classmethod
    def _one_contact_measure(cls, data):
        """contact_gap and contact_tolerance are alternatives: both given is an error; the older
        contact_tolerance alone unsets contact_gap (so the dumped config holds the one given)."""
        if isinstance(data, dict) and data.get("contact_tolerance") is not None:
            if data.get("contact_gap") is not None:
                raise ValueError(
                    f"output.contact_gap = {data['contact_gap']!r} m and output.contact_tolerance = "
                    f"{data['contact_tolerance']!r} (x element_size_contact) are two definitions of contact; "
                    "give one: contact_gap (m, absolute, the default) or the older, mesh-relative "
                    "contact_tolerance (for old configs), not both")
            data = {**data, "contact_gap": None}
        return data

    def contact_threshold(self, element_size_contact: float) -> float:
        """The gap (m) below which an open node counts as contact: contact_gap, or (older configs)
        contact_tolerance x element_size_contact; 0 = the raw node status."""
        if self.contact_tolerance is not None:
            return self.contact_tolerance * element_size_contact
        return self.contact_gap or 0.0


class Config(_Section):
    geometry: Geometry = Geometry()
    material: Material = Material(bulk_to_shear_ratio=20.0)
    contact: Contact = Contact()
    loading: Loading = Loading()
    solver: Solver = Solver()
    output: Output = Output()
