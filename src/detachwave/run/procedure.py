"""Run the two-step procedure (indentation + hold, then sliding) and record it.

The run loop asks one question each frame (:func:`stop_reason`) and records which condition
stopped it in the ``termination`` attribute of result.nc.
"""
from __future__ import annotations

import subprocess
import time as _time
import warnings
from collections import deque
from pathlib import Path

import numpy as np
import xarray as xr

from detachwave._version import __version__
from detachwave.config.load import load_config, to_toml
from detachwave.config.schema import Config
from detachwave.errors import SimulationUnstable, UserInputError
from detachwave.kernels import self_contact as SC
from detachwave.run import checkpoint
from detachwave.run.contact_maps import ContactMapSampler, ContactMapSeries
from detachwave.run.frames import FrameSampler, has_detachment
from detachwave.run.recorder import Recorder, open_result
from detachwave.run.setup import Setup, build

RESULT = "result.nc"


def git_hash() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                             cwd=Path(__file__).parent, timeout=5)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


ELEMENT_NAMES = {2: "CPE4R-like Q4 (one point, FB hourglass)", 3: "C3D8R-like H8 (one point, FB hourglass)"}


def provenance(setup: Setup) -> dict:
    """The result's global attributes (``stiffness_damping`` is the results contract's name of the
    mesh damping's stiffness_damping_time, s)."""
    c, mat = setup.config, setup.model.material
    ws = mat.wave_speeds()
    if setup.arm is not None:       # the pendulum (run/pendulum.py): its parameters; the free arm's speed as V
        from detachwave.run.pendulum import provenance as arm_provenance
        c = c.model_copy(update={"loading": c.loading.model_copy(
            update={"sliding_velocity": setup.arm.omega_bottom * setup.arm.length})})
        return {**_provenance(setup, c, mat, ws), **arm_provenance(setup.arm), "loading_mode": "pendulum",
                "config": to_toml(setup.config)}
    return _provenance(setup, c, mat, ws)


def _provenance(setup: Setup, c, mat, ws) -> dict:
    return dict(
        shear_wave_speed=ws.shear, longitudinal_wave_speed=ws.longitudinal, rayleigh_wave_speed=ws.rayleigh,
        youngs_modulus=mat.youngs_modulus, poisson_ratio=mat.poisson_ratio,
        bulk_to_shear_ratio=mat.bulk_to_shear_ratio, density=mat.density,
        compressibility_input=next(k for k in ("poisson_ratio", "bulk_to_shear_ratio", "d1")
                                   if getattr(c.material, k) is not None),
        sliding_velocity=c.loading.sliding_velocity, dimension=setup.body.dim,
        element=ELEMENT_NAMES[setup.body.dim],
        time_step=setup.integrator.dt, stable_time_step=setup.stable_step,
        stiffness_damping=setup.stiffness_damping_time, mesh_damping_ratio=c.solver.mesh_damping_ratio,
        contact_gap_tolerance=c.output.contact_threshold(c.geometry.element_size_contact),
        evanescent_depth=c.output.evanescent_depth,
        penalty_time_step=setup.penalty_step if np.isfinite(setup.penalty_step) else -1.0,
        n_elements=setup.mesh.n_elements, n_nodes=setup.mesh.n_nodes,
        min_jacobian_ratio=setup.quality["min_jacobian_ratio"], max_aspect_ratio=setup.quality["max_aspect_ratio"],
        indentation_end_time=setup.schedule.indentation_end, sliding_start_time=setup.schedule.slide_start,
        contact_enforcement=c.contact.enforcement, static_friction=c.contact.static_friction,
        kinetic_friction=c.contact.kinetic_friction, friction_decay=c.contact.friction_decay,
        friction_law=c.contact.friction_law, slip_weakening_distance=c.contact.slip_weakening_distance,
        normal_stress_regularization=c.contact.normal_stress_regularization,
        normal_stress_reference_velocity=c.contact.normal_stress_reference_velocity,
        cohesive_zone_length=np.nan, cohesive_zone_elements=np.nan, cohesive_zone_normal_stress=np.nan,
        detachwave_version=__version__, git_hash=git_hash(), config=to_toml(c),
        wall_time=0.0, termination="running",
    )


def prepare_folder(out_dir: Path, overwrite: bool, resume: bool) -> None:
    """The run folder under the rule of :mod:`detachwave.outdir` (a non-empty folder only with
    ``overwrite`` or ``resume``, and only one that detachwave wrote)."""
    from detachwave.outdir import prepare
    prepare(out_dir, overwrite=overwrite, resume=resume, command="run",
            hint=", or --resume to continue its run")


class Run:
    """One run: a setup, its recorder, the frame schedule and the bookkeeping of snapshots."""

    def __init__(self, setup: Setup, out_dir: Path, resume: bool = False):
        self.setup, self.out_dir = setup, Path(out_dir)
        self.dt_initial = setup.integrator.dt      # s, the step of the undeformed mesh (before a resume's state)
        self.sample = FrameSampler(setup)
        self.frame_index = 0
        self.snapshots: dict[str, tuple[float, np.ndarray]] = {}
        self.recent = deque(maxlen=6)        # (time, f_n) of the last frames: "before the first wave"
        self.e_scale = 0.0
        self.wall = 0.0
        self.resumed = False
        self.sc_events = []            # (time s, x, y[, z] m) of each self-contact onset seen at a frame
        self.sc_active = False
        self.fields = None
        if setup.config.output.fields_interval > 0:
            from detachwave.run.fields import FieldWriter
            self.fields = FieldWriter(self.out_dir, setup)
            self.next_field = 0.0
        path = self.out_dir / RESULT
        state = checkpoint.load(self.out_dir, setup.config) if resume else None
        if resume and state is None and path.exists():
            raise UserInputError(f"--resume: no checkpoint in '{self.out_dir}'; rerun without --resume "
                                 "(with --overwrite to replace it)")
        if state is not None:
            checkpoint.check_config(self.out_dir, setup.config)
            checkpoint.check_state(self.out_dir / checkpoint.NAME, state, setup.integrator)
            setup.integrator.load_state(state["integrator"])
            self.frame_index = state["frame_index"]
            self.snapshots = state["snapshots"]
            self.e_scale, self.wall = state["e_scale"], state["wall"]
            self.recent.extend(state["recent"])
            self.sc_events, self.sc_active = list(state.get("sc_events", [])), state.get("sc_active", False)
            if self.fields is not None:
                self.fields.entries = list(state["field_entries"])
                self.next_field = state["next_field"]
            self.recorder = Recorder(path, setup.grid, {}, setup.config.output.flush_frames,
                                     dim=setup.body.dim, resume_frames=state["n_frames"],
                                     pendulum=setup.arm is not None)
            self.resumed = True
        else:
            (self.out_dir / "config.toml").write_text(to_toml(setup.config))
            self.recorder = Recorder(path, setup.grid, provenance(setup), setup.config.output.flush_frames,
                                     dim=setup.body.dim, pendulum=setup.arm is not None)
        self.maps, self.next_map = None, 0.0
        o = setup.config.output
        if setup.body.dim == 3 and o.contact_map_interval > 0:       # 3D: the contact maps for movies
            self.maps = ContactMapSeries(self.recorder, ContactMapSampler(setup, o.contact_map_spacing))
            self.next_map = self.maps.n_maps * o.contact_map_interval

    def next_frame_time(self) -> float:
        return self.frame_index * self.setup.config.output.frame_interval

    def record(self) -> None:
        scalars = self.sample()
        scalars["frame_time_step"] = self.setup.integrator.dt      # the step of the interval just ended
        self.recorder.append(self.setup.integrator.time, scalars, self.sample.contact, self.sample.gap,
                             self.sample.brightness)
        self.e_scale = max(self.e_scale, abs(scalars["ALLWK"]), scalars["ALLKE"] + scalars["ALLIE"])
        self._snapshots()
        self.last = scalars
        if self.maps is not None and self.setup.integrator.time >= self.next_map - 1e-12:
            self.maps.append(self.setup.integrator.time)
            self.next_map += self.setup.config.output.contact_map_interval
        if self.fields is not None and self.setup.integrator.time >= self.next_field * (1 - 1e-9):
            self.fields.write()
            self.next_field += self.setup.config.output.fields_interval

    def _snapshots(self) -> None:
        ig, sched = self.setup.integrator, self.setup.schedule
        t = ig.time
        if t < sched.slide_start - 10 * self.setup.config.output.frame_interval or \
                "before_first_wave" in self.snapshots:
            return
        self.recent.append((t, ig.f_n.copy()))
        if "end_of_indentation" not in self.snapshots and t >= sched.slide_start:
            self.snapshots["end_of_indentation"] = (t, ig.f_n.copy())
            self.cohesive_zone(np.array([f for _, f in self.recent]))      # the last frames
        status, height = self.sample.line_state()
        min_gap = 0.2 * self.setup.config.geometry.element_size_contact
        if t > sched.slide_start and has_detachment(status > 0, height, min_gap):
            self.snapshots["before_first_wave"] = self.recent[0]

    def cohesive_zone(self, f_n: np.ndarray) -> dict:
        """The cohesive-zone estimate of the friction law at the start of sliding (from the normal
        forces ``f_n`` (frames, n_c) of the last frames: :func:`detachwave.kernels.friction.cohesive_zone`) into the result's
        attributes; a :class:`~detachwave.kernels.friction.CohesiveZoneWarning` when N_c < 3."""
        from detachwave.kernels import friction as FR
        setup = self.setup
        h = setup.config.geometry.element_size_contact
        estimate = FR.cohesive_zone(setup.integrator.contact, setup.model.material, h, f_n)
        self.recorder.set_attrs(**estimate)
        message = FR.cohesive_zone_warning(estimate, h)
        if message:
            warnings.warn(message, FR.CohesiveZoneWarning, stacklevel=2)
        return estimate

    def stop_reason(self) -> str | None:
        """None while the run should go on; else why it stops ('completed' or an instability)."""
        ig, setup = self.setup.integrator, self.setup
        s = self.last
        if not np.isfinite(s["ETOTAL"]):
            return f"unstable: NaN in the state {self.where()}"
        drift = abs(s["ETOTAL"])
        # energies below ~1e-9 of mu * width^2 (J/m) are round-off: no balance check there
        floor = 1e-9 * setup.model.material.shear_modulus * setup.config.geometry.width ** 2
        if drift > setup.config.solver.energy_error_limit * max(self.e_scale, floor):
            return (f"unstable: energy balance broken (|ETOTAL| = {drift:.3g} J/m against "
                    f"max(ALLWK, ALLKE + ALLIE) = {self.e_scale:.3g} J/m) {self.where()}")
        self._self_contact_events()
        if ig.time >= setup.schedule.end * (1 - 1e-12):
            return "completed"
        return None

    MIN_STEP_FRACTION = 0.01    # the adaptive step may not fall below this fraction of the initial one
    # steps at least between two evaluations of the deformed stable step, by dimension: the pass costs
    # ~0.14-0.27 (Q4) and ~0.4-0.85 (H8) of one step (docs/numerics.md), so frames of fewer steps than this
    # re-evaluate every few frames and the pass stays at ~2 % of the run
    ADAPT_MIN_STEPS = {2: 8, 3: 32}

    def adapt_time_step(self) -> str | None:
        """solver.adaptive_time_step (not with force_time_step): the step of the next frame interval,
        dt = min(initial step, safety_factor x the deformed mesh's stable step)
        (:meth:`~detachwave.integrate.explicit.Explicit.current_stable_step`, with the penalty and
        self-contact springs); it shrinks while elements are sheared or compressed and comes back
        when they recover. Evaluated every ceil(:attr:`ADAPT_MIN_STEPS` x dt_0 / frame_interval)
        frames (every frame where a frame holds that many initial steps). Returns the instability message when dt would fall below
        :attr:`MIN_STEP_FRACTION` of the initial step, else None."""
        sv, ig = self.setup.config.solver, self.setup.integrator
        if not sv.adaptive_time_step or sv.force_time_step:
            return None
        # every `every` frames, `every` fixed from the initial step: a function of the frame index
        # alone, so that a resumed run evaluates at the same frames as an uninterrupted one
        k = self.ADAPT_MIN_STEPS[self.setup.body.dim]
        every = max(1, int(np.ceil(k * self.dt_initial / self.setup.config.output.frame_interval - 1e-9)))
        if self.frame_index % every:
            return None
        dt = min(self.dt_initial, sv.safety_factor * ig.current_stable_step())
        if not dt >= self.MIN_STEP_FRACTION * self.dt_initial:       # NaN too
            d = ig._deformed_step
            e = int(np.argmin(d.lengths))
            xc = (self.setup.mesh.nodes + ig.u)[self.setup.mesh.elements[e]].mean(axis=0)
            return (f"unstable: the stable step of the deformed mesh fell to {dt / sv.safety_factor:.3g} s, below "
                    f"{self.MIN_STEP_FRACTION:g} of the initial step {self.dt_initial:.3g} s / safety_factor, at "
                    f"t = {ig.time * 1e3:.4f} ms: element {e} at ({xc[0] * 1e3:.2f}, {xc[1] * 1e3:.2f}) mm is "
                    f"crushed (length {d.lengths[e]:.3g} m); likely the loading (indentation, friction or sliding "
                    "speed) is too severe for this mesh")
        ig.set_time_step(dt)
        return None

    def _self_contact_events(self) -> None:
        """Record a self-contact onset (time, position of the deepest pair) when pairs are active at
        this frame and were not at the last one."""
        sc = self.setup.integrator.self_contact
        active = bool(sc.state[SC.S_ACTIVE] > 0)
        if active and not self.sc_active:
            dim = self.setup.body.dim
            self.sc_events.append((self.setup.integrator.time,
                                   *(float(v) for v in sc.state[SC.S_LAST_X:SC.S_LAST_X + dim])))
        self.sc_active = active

    def self_contact_attrs(self) -> dict:
        """The run's self-contact record: first contact (time s, x, y[, z] m, from the step loop; -1 /
        NaN without one), the number of onsets seen at frames with their times and positions, and
        the deepest penetration (m) and its fraction of the element size."""
        sc, dim = self.setup.integrator.self_contact, self.setup.body.dim
        first = sc.state[SC.S_FIRST_T]
        names = "xyz"[:dim]
        ev = np.array(self.sc_events, float).reshape(-1, dim + 1)
        out = {"self_contact_time": float(first),
               "self_contact_events": int(ev.shape[0]),
               "self_contact_event_time": ev[:, 0],
               "self_contact_max_penetration": float(sc.state[SC.S_MAX_PEN]),
               "self_contact_max_penetration_fraction": float(sc.state[SC.S_PEN_REL])}
        for d, n in enumerate(names):
            out[f"self_contact_{n}"] = float(sc.state[SC.S_FIRST_X + d]) if first >= 0 else np.nan
            out[f"self_contact_event_{n}"] = ev[:, 1 + d]
        return out

    def where(self) -> str:
        """When and where a blow-up is: the element whose nodes move fastest, and the likely cause."""
        ig, mesh = self.setup.integrator, self.setup.mesh
        speed = np.nan_to_num(np.linalg.norm(ig.v, axis=1), nan=np.inf)
        e = int(np.argmax(speed[mesh.elements].max(axis=1)))
        xc = np.nan_to_num(mesh.nodes[mesh.elements[e]] + ig.u[mesh.elements[e]]).mean(axis=0)
        forced = self.setup.config.solver.time_step > 0
        cause = ("the forced time step is above the stable one (solver.time_step with force_time_step)" if forced
                 else "the time step (lower solver.safety_factor), the mesh or the loading rate")
        return (f"at t = {ig.time * 1e3:.4f} ms, fastest at element {e}, position ({xc[0] * 1e3:.2f}, "
                f"{xc[1] * 1e3:.2f}) mm; likely cause: {cause}")

    def inversion_message(self) -> str:
        ig, mesh = self.setup.integrator, self.setup.mesh
        e = int(np.argmin(np.where(np.isfinite(ig.J_el), ig.J_el, -np.inf)))
        xc = (mesh.nodes + ig.u)[mesh.elements[e]].mean(axis=0)
        near_bottom = np.isin(mesh.elements[e], self.setup.bottom).any()
        cause = ("a surface element at the contact: likely the loading (indentation, friction or sliding speed) "
                 "is too severe for this mesh" if near_bottom else
                 "likely the time step (lower solver.safety_factor) or a too coarse mesh")
        return (f"unstable: element {e} inverted (det F = {ig.J_el[e]:.3g}) at t = {ig.time * 1e3:.4f} ms, "
                f"position ({xc[0] * 1e3:.2f}, {xc[1] * 1e3:.2f}) mm; {cause}")

    def finish(self, termination: str) -> None:
        node_x0 = self.setup.mesh.nodes[self.setup.bottom, 0]
        self.recorder.write_node_forces(node_x0, self.snapshots)
        ig = self.setup.integrator
        self.recorder.flush()
        steps = self.recorder._datasets()["frame_time_step"][:]           # every frame, a resume's too
        self.recorder.set_attrs(min_time_step=float(np.min(steps)) if steps.size else ig.dt)
        self.recorder.set_attrs(wall_time=self.wall, termination=termination, n_steps=ig.steps,
                                first_wave_detected=int("before_first_wave" in self.snapshots),
                                **self.self_contact_attrs())
        self.recorder.close()


def run_loop(run: Run, progress=None) -> str:
    """Advance frame by frame until stop_reason() says so. Returns the termination string."""
    setup, ig = run.setup, run.setup.integrator
    interval = setup.config.output.checkpoint_interval
    last_ckpt = _time.perf_counter()
    start = _time.perf_counter() - run.wall
    if not run.resumed:
        run.record()
        run.frame_index = 1
    while True:
        while run.next_frame_time() <= ig.time * (1 + 1e-12):   # frame interval < time step:
            run.frame_index += 1                                # a frame every step
        reason = run.adapt_time_step()      # solver.adaptive_time_step: the step of this frame interval
        if reason:
            return reason
        n = ig.advance_to(run.next_frame_time())
        run.wall = _time.perf_counter() - start
        if n < 0:
            return run.inversion_message()
        run.record()
        run.frame_index += 1
        reason = run.stop_reason()
        if reason:
            return reason
        if progress is not None:
            progress(ig.time, setup.schedule.end, ig.steps, run.wall)
        if interval > 0 and _time.perf_counter() - last_ckpt > interval:
            run.recorder.sync()
            checkpoint.save(run)
            last_ckpt = _time.perf_counter()


def set_threads(threads: int) -> int:
    """numba threads for the run, never more than numba's pool: ``threads``, or 1 when 0
    (automatic). No automatic second thread: with the SIMD-block kernels one thread ran at 44 M
    element-cycles/s at 40k Q4 elements and two at 20 M (benchmarks/bench_q4.py, a 2-vCPU machine
    with another process on the second vCPU); ``solver.threads = 2`` opts in where a second core
    is free."""
    import numba

    from detachwave.kernels import configure_threading

    configure_threading()                   # before numba launches its threads
    pool = numba.config.NUMBA_NUM_THREADS
    n = max(1, min(int(threads) if threads > 0 else 1, pool))
    numba.set_num_threads(n)
    return n


def simulate(config: Config, out_dir, progress: bool = True, resume: bool = False,
             overwrite: bool = False, analyze: bool = True, figure_format: str = "png", mesh=None) -> xr.Dataset:
    """Run ``config`` into the run folder ``out_dir`` and return result.nc as a Dataset (with
    ``analyze``, the analysis and its figures as ``figure_format``: png, pdf or svg).

    ``mesh``: a ``meshio.Mesh`` to simulate as the body (``geometry.kind = "mesh"``, with the
    config's ``geometry.mesh_units`` and ``mesh_sets``; :mod:`detachwave.mesh.importer`); it is
    kept in the run folder as ``mesh.inp``, which the folder's config.toml names.

    Raises :class:`SimulationUnstable` (after keeping the frames written so far) when the run goes
    unstable; Ctrl-C closes the file cleanly (termination 'interrupted') and re-raises.
    """
    if isinstance(config, (str, Path)):
        config = load_config(config)
    out_dir = Path(out_dir)
    from detachwave.run.estimate import check_fits
    if mesh is not None:                # a meshio.Mesh: checked before the folder is made, then kept in it
        from detachwave.mesh.importer import keep_in
        keep = keep_in(config, mesh, out_dir)
        prepare_folder(out_dir, overwrite, resume)
        config = keep()
    check_fits(config)                  # from the config alone: refuse what would not fit in memory
    if mesh is None:
        prepare_folder(out_dir, overwrite, resume)
    set_threads(config.solver.threads)
    target = None
    ld = config.loading
    if (ld.normal_force > 0 or ld.mean_pressure > 0) and not resume:
        from detachwave.run.target_load import depth_for_force, replace_loading
        depth, reached, tries = depth_for_force(config)
        name = "mean_pressure" if ld.mean_pressure > 0 else "normal_force"
        target = {f"{name}_target": getattr(ld, name), f"{name}_reached": reached,
                  "load_control_tries": tries, "indentation_depth_found": depth}
        config = config.model_copy(update={"loading": replace_loading(config, depth, ld.normal_force,
                                                                        ld.mean_pressure)})
    setup = build(config)
    setup.integrator.serial = set_threads(config.solver.threads) == 1
    run = Run(setup, out_dir, resume=resume)
    if target:
        run.recorder.set_attrs(**target)
    from detachwave.run.progress import progress_reporter
    termination = "interrupted"
    try:
        with progress_reporter(progress, setup) as report:
            termination = run_loop(run, report)
    finally:
        run.finish(termination)
    if termination != "completed":
        raise SimulationUnstable(f"{termination}. The {run.recorder.n_frames} frames recorded before it are kept in "
                                 f"{out_dir / RESULT}")
    checkpoint.remove(out_dir)
    ds = open_result(out_dir / RESULT)
    if analyze:
        _analyze(ds, out_dir, figure_format)
    return ds


def _analyze(ds: xr.Dataset, out_dir: Path, figure_format: str = "png") -> None:
    from detachwave.analysis import analyze as _an, write_outputs
    write_outputs(_an(ds), ds, out_dir, figure_format=figure_format)
