"""Load a generated model and evaluate it: one Python API over the CasADi and C backends.

    model = load_model("one_tank", backend="c")     # or a vehicle file, or a folder
    xdot = model.xdot(x, u, p)

The C backend compiles generated/<name>/<name>_model.c once into a shared library cached
under build/lib/ (keyed by the source hash) and calls it through ctypes.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from slosh.generator.paths import cache_dir, generated_dir

LIB_CACHE = cache_dir("lib")
# -ffp-contract=off: no fused multiply-adds where the compiler may choose them (clang
# contracts by default on FMA targets): the C evaluates every expression in IEEE double as
# written, like the Python side, on every CPU and compiler
CFLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-Wall", "-Wextra",
          "-Werror"]


class ModelError(RuntimeError):
    """A model cannot be loaded or evaluated (missing files, singular mass matrix)."""


class Model:
    """A generated vehicle model. Vectors follow docs/conventions.md (names in `states` ...)."""

    def __init__(self, folder: Path, manifest: dict, backend: str):
        self.folder = folder
        self.manifest = manifest
        self.backend = backend
        self.name: str = manifest["name"]
        self.states: tuple[str, ...] = tuple(manifest["states"])
        self.inputs: tuple[str, ...] = tuple(manifest["inputs"])
        self.params: tuple[str, ...] = tuple(manifest["params"])
        self.outputs: tuple[str, ...] = tuple(manifest["outputs"])
        self.tanks: list[dict] = manifest["tanks"]
        self.nx, self.nu, self.np, self.ny = (len(v) for v in (
            self.states, self.inputs, self.params, self.outputs))
        self.n_modes: int = manifest["sizes"]["n_modes"]
        self.n_speeds = 6 + 2 * self.n_modes
        self._index = {
            kind: {n: i for i, n in enumerate(names)}
            for kind, names in (("x", self.states), ("u", self.inputs), ("p", self.params),
                                ("y", self.outputs))
        }

    # --- names -----------------------------------------------------------------------------
    def index(self, kind: str, name: str) -> int:
        """Position of `name` in vector `kind` ('x', 'u', 'p' or 'y')."""
        try:
            return self._index[kind][name]
        except KeyError:
            raise KeyError(f"{self.name}: no {kind!r} entry named {name!r}") from None

    def slice_modes(self) -> tuple[slice, slice]:
        """Slices of the pendulum angles and angle rates in x."""
        n = 2 * self.n_modes
        return slice(13, 13 + n), slice(13 + n, 13 + 2 * n)

    def nominal_params(self) -> np.ndarray:
        return np.array(self.manifest["nominal_params"], dtype=float)

    def initial_state(self) -> np.ndarray:
        return np.array(self.manifest["initial_state"], dtype=float)

    # --- evaluation (backends override) ----------------------------------------------------
    # chart: per mode 0/1, the chart of its angles (docs/conventions.md "Pendulum charts");
    # None or all 0: the plain functions (chart 0 everywhere).
    def xdot(self, x, u, p, chart=None) -> np.ndarray:
        raise NotImplementedError

    def outputs_at(self, x, u, p, chart=None) -> np.ndarray:
        raise NotImplementedError

    def mass_matrix(self, x, p, chart=None) -> np.ndarray:
        raise NotImplementedError

    def forcing(self, x, u, p, chart=None) -> np.ndarray:
        raise NotImplementedError

    def rk4_step(self, x, u, p, h: float, chart=None) -> np.ndarray:
        raise NotImplementedError


class CasadiModel(Model):
    def __init__(self, folder: Path, manifest: dict):
        super().__init__(folder, manifest, "casadi")
        import casadi as ca

        self._f = {}
        for key in ("xdot", "outputs", "mass_matrix", "forcing", "rk4_step", "xdot_chart",
                    "outputs_chart"):
            path = folder / f"{self.name}_{key}.casadi"
            if path.is_file():
                self._f[key] = ca.Function.load(str(path))
            elif not key.endswith("_chart"):  # older models have no charts: chart 0 only
                raise ModelError(f"{path}: missing; regenerate with `python -m generator build`")

    def function(self, key: str):
        """The casadi.Function itself (for AD, linearisation, embedding in OCPs)."""
        return self._f[key]

    def xdot(self, x, u, p, chart=None):
        if _plain(chart):
            return np.asarray(self._f["xdot"](x, u, p)).ravel()
        return np.asarray(self._chart_fn("xdot")(x, u, p, _chart_vec(chart))).ravel()

    def outputs_at(self, x, u, p, chart=None):
        if _plain(chart):
            return np.asarray(self._f["outputs"](x, u, p)).ravel()
        return np.asarray(self._chart_fn("outputs")(x, u, p, _chart_vec(chart))).ravel()

    def _chart_fn(self, key: str):
        if f"{key}_chart" not in self._f:
            raise ModelError(f"{self.name}: generated without pendulum charts (regenerate it)")
        return self._f[f"{key}_chart"]

    def mass_matrix(self, x, p, chart=None):
        _plain_only(chart, "mass_matrix")
        return np.asarray(self._f["mass_matrix"](x, p))

    def forcing(self, x, u, p, chart=None):
        _plain_only(chart, "forcing")
        return np.asarray(self._f["forcing"](x, u, p)).ravel()

    def rk4_step(self, x, u, p, h, chart=None):
        if _plain(chart):
            return np.asarray(self._f["rk4_step"](x, u, p, h)).ravel()
        k1 = self.xdot(x, u, p, chart)  # as the C <name>_rk4_step_chart
        k2 = self.xdot(x + 0.5 * h * k1, u, p, chart)
        k3 = self.xdot(x + 0.5 * h * k2, u, p, chart)
        k4 = self.xdot(x + h * k3, u, p, chart)
        return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


_DP = ctypes.POINTER(ctypes.c_double)
_IP = ctypes.POINTER(ctypes.c_int)


def _plain(chart) -> bool:
    return chart is None or not np.any(chart)


def _plain_only(chart, what: str) -> None:
    if not _plain(chart):
        raise ModelError(f"{what} in chart 1: the C backend has it (<name>_{what}_chart), "
                         "the CasADi files only xdot_chart and outputs_chart")


def _chart_vec(chart) -> np.ndarray:
    return np.asarray(chart, dtype=float)


def _as_c(a, n: int, what: str) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=float)
    if arr.shape != (n,):
        raise ValueError(f"{what}: expected shape ({n},), got {arr.shape}")
    return arr


class CModel(Model):
    def __init__(self, folder: Path, manifest: dict):
        super().__init__(folder, manifest, "c")
        lib_path = compile_shared(folder / f"{self.name}_model.c")
        self._lib = ctypes.CDLL(str(lib_path))
        for fn in ("xdot", "outputs", "forcing"):
            getattr(self._lib, f"{self.name}_{fn}").argtypes = [_DP, _DP, _DP, _DP]
        self._lib[f"{self.name}_mass_matrix"].argtypes = [_DP, _DP, _DP]
        self._lib[f"{self.name}_rk4_step"].argtypes = [_DP, _DP, _DP, ctypes.c_double, _DP]
        self._has_charts = hasattr(self._lib, f"{self.name}_chart_switch")  # older: chart 0
        if self._has_charts:
            for fn in ("xdot_chart", "outputs_chart", "forcing_chart"):
                self._lib[f"{self.name}_{fn}"].argtypes = [_DP, _DP, _DP, _IP, _DP]
            self._lib[f"{self.name}_mass_matrix_chart"].argtypes = [_DP, _DP, _IP, _DP]
            self._lib[f"{self.name}_rk4_step_chart"].argtypes = [_DP, _DP, _DP, _IP,
                                                                 ctypes.c_double, _DP]
            self._lib[f"{self.name}_chart_switch"].argtypes = [_DP, _IP]

    def _chart(self, chart) -> np.ndarray:
        if not self._has_charts:
            raise ModelError(f"{self.name}: generated without pendulum charts (regenerate it)")
        arr = np.ascontiguousarray(chart, dtype=np.intc)
        if arr.shape != (self.n_modes,) or np.any((arr != 0) & (arr != 1)):
            raise ValueError(f"chart: expected {self.n_modes} values 0 or 1, got {chart!r}")
        return arr

    def chart_switch(self, x, chart) -> tuple[np.ndarray, np.ndarray, int]:
        """The generated switch rule (<name>_chart_switch): (x, chart, modes switched)."""
        xs, cs = _as_c(x, self.nx, "x").copy(), self._chart(chart).copy()
        n = self._lib[f"{self.name}_chart_switch"](xs.ctypes.data_as(_DP), cs.ctypes.data_as(_IP))
        return xs, cs.astype(int), int(n)

    def _call(self, fn: str, n_out: int, *args) -> np.ndarray:
        out = np.empty(n_out)
        ptrs = [(a.ctypes.data_as(_IP) if a.dtype == np.intc else a.ctypes.data_as(_DP))
                if isinstance(a, np.ndarray) else a for a in args]
        status = self._lib[f"{self.name}_{fn}"](*ptrs, out.ctypes.data_as(_DP))
        if status == -2:  # <NAME>_ERR_QUATERNION
            if not all(np.all(np.isfinite(a)) for a in args
                       if isinstance(a, np.ndarray) and a.dtype != np.intc):
                # a blow-up, not a bad attitude given by the user: the integrators' one-line
                # error (runtime/cli.py)
                raise FloatingPointError(f"state became non-finite ({self.name}_{fn}: q_SN)")
            raise ModelError(f"{self.name}_{fn}: attitude quaternion q_SN is zero or not finite")
        if status != 0:
            raise ModelError(f"{self.name}_{fn}: mass matrix not positive definite "
                             "(pendulum at its joint singularity?)")
        return out

    def _xup(self, x, u, p):
        return (_as_c(x, self.nx, "x"), _as_c(u, self.nu, "u"), _as_c(p, self.np, "p"))

    def xdot(self, x, u, p, chart=None):
        if _plain(chart):
            return self._call("xdot", self.nx, *self._xup(x, u, p))
        return self._call("xdot_chart", self.nx, *self._xup(x, u, p), self._chart(chart))

    def outputs_at(self, x, u, p, chart=None):
        if _plain(chart):
            return self._call("outputs", self.ny, *self._xup(x, u, p))
        return self._call("outputs_chart", self.ny, *self._xup(x, u, p), self._chart(chart))

    def mass_matrix(self, x, p, chart=None):
        args = [_as_c(x, self.nx, "x"), _as_c(p, self.np, "p")]
        if _plain(chart):
            M = self._call("mass_matrix", self.n_speeds**2, *args)
        else:
            M = self._call("mass_matrix_chart", self.n_speeds**2, *args, self._chart(chart))
        return M.reshape(self.n_speeds, self.n_speeds)

    def forcing(self, x, u, p, chart=None):
        if _plain(chart):
            return self._call("forcing", self.n_speeds, *self._xup(x, u, p))
        return self._call("forcing_chart", self.n_speeds, *self._xup(x, u, p),
                          self._chart(chart))

    def rk4_step(self, x, u, p, h, chart=None):
        if _plain(chart):
            return self._call("rk4_step", self.nx, *self._xup(x, u, p), ctypes.c_double(h))
        return self._call("rk4_step_chart", self.nx, *self._xup(x, u, p), self._chart(chart),
                          ctypes.c_double(h))


def compile_shared(source: Path, cache: Path = LIB_CACHE, extra_sources: tuple[Path, ...] = (),
                   flags: tuple[str, ...] = (), name: str | None = None) -> Path:
    """Compile C sources into a cached shared library (atomic, keyed by the hash of every
    source and flag). extra_sources/flags: more files (headers found through -I flags count
    only if listed) and compiler flags; name: the library's stem (default: the source's)."""
    h = hashlib.sha256()
    for path in (source, *extra_sources):
        h.update(Path(path).read_bytes())
    h.update(repr((CFLAGS, flags)).encode())
    digest = h.hexdigest()[:16]
    cache.mkdir(parents=True, exist_ok=True)
    lib = cache / f"lib{name or source.stem}-{digest}.so"
    if lib.is_file():
        return lib
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        raise ModelError(f"C compiler {cc!r} not found (set CC)")
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=cache)
    os.close(fd)
    c_files = [str(p) for p in (source, *extra_sources) if str(p).endswith(".c")]
    cmd = [cc, *CFLAGS, *flags, "-o", tmp, *c_files, "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        os.unlink(tmp)
        raise ModelError(f"compiling {source} failed:\n{res.stderr}")
    os.replace(tmp, lib)
    return lib


def load_model(what: str | Path, backend: str = "casadi") -> Model:
    """Load a model by vehicle name, generated folder, or vehicle file (built if needed)."""
    path = Path(what)
    if path.suffix in (".yaml", ".yml"):
        from slosh.generator.build import build

        folder = build(path).out_dir
    elif path.is_dir():
        folder = path
    else:
        folder = generated_dir() / str(what)
    manifest_path = folder / "manifest.json"
    if not manifest_path.is_file():
        raise ModelError(f"{folder}: no generated model (run `python -m generator build`)")
    manifest = json.loads(manifest_path.read_text())
    if backend == "casadi":
        return CasadiModel(folder, manifest)
    if backend == "c":
        return CModel(folder, manifest)
    raise ModelError(f"backend: got {backend!r}: expected 'casadi' or 'c'")
