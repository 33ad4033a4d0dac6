"""3D contact maps for movies: the contact indicator of the contact surface on a uniform lab
(x, y) grid (the kymograph's contact measure: an open node less than ``output.contact_gap`` above
the substrate counts as contact), sampled every ``output.contact_map_interval`` and appended to result.nc (an addition
to the frame sampler, :mod:`detachwave.run.frames`)."""
from __future__ import annotations

import numpy as np

from detachwave import contract as C
from detachwave.kernels.surface import contact_map


class ContactMapSampler:
    """Contact indicator of the bottom on a uniform lab (x, y) grid of spacing ``spacing`` (m)
    covering the body's footprint; ``__call__`` returns a (n_y, n_x) float32 map. ``tol`` (m): the
    gap below which an open node counts as contact (default the config's
    :meth:`~detachwave.config.schema.Output.contact_threshold`; 0 = the raw status)."""

    def __init__(self, setup, spacing: float, faces: np.ndarray | None = None, tol: float | None = None):
        self.setup = setup
        c = setup.config
        self.tol = c.output.contact_threshold(c.geometry.element_size_contact) if tol is None else float(tol)
        nodes = setup.mesh.nodes[setup.bottom]
        self.faces = setup.body.contact_faces if faces is None else faces
        half = np.abs(nodes[:, :2]).max(axis=0)
        n = np.floor(half / spacing + 1e-9).astype(int)
        self.x = spacing * np.arange(-n[0], n[0] + 1)
        self.y = spacing * np.arange(-n[1], n[1] + 1)
        self.buffer = np.zeros((self.y.size, self.x.size))

    def __call__(self) -> np.ndarray:
        s, ig = self.setup, self.setup.integrator
        contact_map(s.mesh.nodes, ig.u, ig.status, s.bottom, self.faces, self.x, self.y, self.buffer, self.tol)
        return self.buffer.astype(np.float32)


class ContactMapSeries:
    """Appends contact maps to the recorder's h5netcdf file: dims ``map_time`` (unlimited),
    ``map_y``, ``map_x``; variables ``contact_map_time`` (s), ``contact_map`` (map_time, map_y,
    map_x) (1). The datasets are looked up in the recorder's current file at every append (the
    recorder closes and reopens it at checkpoints)."""

    def __init__(self, recorder, sampler: ContactMapSampler):
        self.recorder, self.sampler = recorder, sampler
        file = recorder.file
        if "map_time" not in file.dimensions:
            file.dimensions.update({"map_time": None, "map_y": sampler.y.size, "map_x": sampler.x.size})
            for name, data in (("map_x", sampler.x), ("map_y", sampler.y)):
                file.create_variable(name, (name,), "f8", data=data).attrs.update(C.VARIABLES[name].attrs(3))
            zlib = dict(compression="gzip", compression_opts=C.COMPLEVEL, shuffle=True)
            t = file.create_variable("contact_map_time", ("map_time",), "f8", chunks=(256,), **zlib)
            t.attrs.update(C.VARIABLES["contact_map_time"].attrs(3))
            chunk = (1, sampler.y.size, sampler.x.size)
            m = file.create_variable("contact_map", ("map_time", "map_y", "map_x"), "f4", chunks=chunk, **zlib)
            m.attrs.update(C.VARIABLES["contact_map"].attrs(3))

    def _datasets(self):
        g = self.recorder.file._h5group
        return g["contact_map_time"], g["contact_map"]

    @property
    def n_maps(self) -> int:
        return int(self._datasets()[0].shape[0])

    def append(self, t: float) -> None:
        times, maps = self._datasets()
        n = int(times.shape[0])
        times.resize(n + 1, axis=0)
        maps.resize(n + 1, axis=0)
        times[n] = t
        maps[n] = self.sampler()
