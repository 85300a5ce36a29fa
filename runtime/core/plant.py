"""A generated plant (generated/<name>/<name>_plant.{h,c}) from Python, through ctypes.

    plant = Plant(load_model("alina_like", backend="c"))
    plant.init(0.0)                        # the vehicle's initial state and default settings
    u = plant.zeros("u"); u[plant.index("u", "throttle_main")] = 0.8
    plant.set_inputs(u)
    plant.step(0.01)
    y = plant.outputs()

Vectors are named in the model's manifest ("plant": states, inputs, settings, outputs); the
instance is a buffer of the C struct's size (sl_plant_size), so no field list is kept here.
The library also holds runtime/core/c/driver.c, the scheduling loop of engine "c"
(runtime/core/plantloop.py).
"""

from __future__ import annotations

import ctypes
import math
from pathlib import Path

import numpy as np

from slosh.runtime.core.model import ModelError, compile_shared

C_DIR = Path(__file__).resolve().parent / "c"
_DP = ctypes.POINTER(ctypes.c_double)
HOOK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, _DP, _DP)

ERRORS = {
    -1: "non-finite input", -2: "setting out of range", -3: "non-finite or impossible state",
    -4: "degenerate attitude (|q_SN| below 1e-6 or not finite)",
    -5: "mass matrix not positive definite (pendulum at its joint singularity?)",
    -6: "negative liquid mass (a tank ran dry)", -7: "step length not positive and finite",
    -8: "the external hook failed or gave a non-finite value",
    -9: "a result that is not finite (the state blew up or a value overflowed)",
    -10: "a parameter that is not physical (a negative mass or length, an inertia tensor not "
         "positive definite or breaking the triangle inequality)",
    -11: "the hinge laws are too stiff for the sub-steps of this step (the damping needs more "
         "than 256 sub-steps per step setting)",
}
# the vector bad_index names, per error code (-9: that of the call, below)
_BAD_KIND = {-1: "u", -2: "s", -3: "z", -4: "z", -6: "z", -10: "p", -11: "s"}
_RESULT_KIND = {"step": "z", "advance": "z", "outputs": "y", "derivatives": "z",
                "event_indicators": "g"}


class PlantError(ModelError):
    """A plant function returned an error code."""

    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code = code


def compile_plant(model) -> Path:
    """The model's C, its plant and the runtime's driver, one cached shared library."""
    folder, name = model.folder, model.name
    src = folder / f"{name}_plant.c"
    if "plant" not in model.manifest or not src.is_file():
        raise ModelError(f"{folder}: generated before the plant existed (no {name}_plant.c); "
                         "regenerate it with `python -m generator build`")
    return compile_shared(
        folder / f"{name}_model.c",
        extra_sources=(src, folder / f"{name}_plant.h", folder / f"{name}_model.h",
                       C_DIR / "driver.c"),
        flags=(f"-DSL_MODEL={name}", f'-DSL_HEADER="{name}_plant.h"', f"-I{folder}"),
        name=f"{name}_plant")


class Plant:
    """One instance of a generated plant (several may share a library)."""

    def __init__(self, model, lib: ctypes.CDLL | None = None):
        self.model = model
        self.name = model.name
        info = model.manifest.get("plant")
        if info is None or "indicators" not in info:
            raise ModelError(f"{model.folder}: generated before this plant version; regenerate "
                             "it with `python -m generator build`")
        self.names = {"z": tuple(info["states"]), "u": tuple(info["inputs"]),
                      "s": tuple(info["settings"]), "y": tuple(info["outputs"]),
                      "g": tuple(info["indicators"])}
        self.law_tanks = tuple(info["law_tanks"])
        self.names["p"] = tuple(model.manifest["params"])
        self._index = {k: {n: i for i, n in enumerate(v)} for k, v in self.names.items()}
        self.lib = lib or ctypes.CDLL(str(compile_plant(model)))
        self.lib.sl_plant_size.restype = ctypes.c_long
        self.buffer = ctypes.create_string_buffer(int(self.lib.sl_plant_size()))
        self.ptr = ctypes.cast(self.buffer, ctypes.c_void_p)
        self._hook = None
        self.hook_error: BaseException | None = None
        n = self.name
        for fn, args in (("init", [ctypes.c_void_p, ctypes.c_double, _DP, _DP]),
                         ("set_settings", [ctypes.c_void_p, _DP]),
                         ("set_inputs", [ctypes.c_void_p, _DP]),
                         ("set_params", [ctypes.c_void_p, _DP]),
                         ("set_state", [ctypes.c_void_p, ctypes.c_double, _DP]),
                         ("step", [ctypes.c_void_p, ctypes.c_double]),
                         ("advance", [ctypes.c_void_p, ctypes.c_double]),
                         ("update", [ctypes.c_void_p]),
                         ("derivatives", [ctypes.c_void_p, ctypes.c_double, _DP, _DP]),
                         ("outputs", [ctypes.c_void_p, _DP]),
                         ("event_indicators", [ctypes.c_void_p, _DP])):
            getattr(self.lib, f"{n}_plant_{fn}").argtypes = args
        for fn in ("get_state", "default_settings", "default_state"):
            getattr(self.lib, f"{n}_plant_{fn}").restype = None
        getattr(self.lib, f"{n}_plant_get_state").argtypes = [ctypes.c_void_p, _DP]
        getattr(self.lib, f"{n}_plant_mass_flow").argtypes = [ctypes.c_void_p, _DP]
        getattr(self.lib, f"{n}_plant_mass_flow").restype = None
        getattr(self.lib, f"{n}_plant_set_hook").argtypes = [ctypes.c_void_p] * 3
        getattr(self.lib, f"{n}_plant_set_hook").restype = None
        self.lib.sl_bad_index.argtypes = [ctypes.c_void_p]
        self.lib.sl_limit.argtypes = [ctypes.c_void_p]
        self.lib.sl_limit.restype = ctypes.c_double
        self.lib.sl_time.argtypes = [ctypes.c_void_p]
        self.lib.sl_time.restype = ctypes.c_double
        getattr(self.lib, f"{n}_plant_default_settings").argtypes = [_DP]
        getattr(self.lib, f"{n}_plant_default_state").argtypes = [_DP]

        # buffers of state and outputs, and the two functions a run calls at every sample
        self._z, self._y = self.zeros("z"), self.zeros("y")
        self._z_ptr, self._y_ptr = self._z.ctypes.data_as(_DP), self._y.ctypes.data_as(_DP)
        self._get_state, self._outputs = self._fn("get_state"), self._fn("outputs")
        self._set_inputs = self._fn("set_inputs")
        self.u = self.zeros("u")  # the inputs apply_inputs() passes
        self._u_ptr = self.u.ctypes.data_as(_DP)

    # --- names ---------------------------------------------------------------------------
    def index(self, kind: str, name: str) -> int:
        """Position of `name` in vector `kind` ('z', 'u', 's', 'y' or 'g')."""
        try:
            return self._index[kind][name]
        except KeyError:
            raise KeyError(f"{self.name} plant: no {kind!r} entry named {name!r}") from None

    def zeros(self, kind: str) -> np.ndarray:
        return np.zeros(len(self.names[kind]))

    # --- calls ----------------------------------------------------------------------------
    def _fn(self, fn: str):
        return getattr(self.lib, f"{self.name}_plant_{fn}")  # cached (lib[...] is not)

    def check(self, rc: int, what: str) -> int:
        """rc, or the error it codes raised with its cause: the entry at fault and, for a
        refused value, the bound it broke (an exception of the hook: that exception). The
        failed call left the instance as it was."""
        if rc >= 0:
            return rc
        if rc == -8 and self.hook_error is not None:
            err, self.hook_error = self.hook_error, None
            raise err
        bad = self.bad_index()
        where = ""
        kind = _RESULT_KIND.get(what) if rc == -9 else _BAD_KIND.get(rc)
        if rc == -1 and what == "set_params":
            kind = "p"
        if kind is not None and 0 <= bad < len(self.names[kind]):
            where = f" ({self.names[kind][bad]})"
        elif rc == -9 and what == "step" and bad == -1:
            where = " (the accelerations at the step end)"
        limit = float(self.lib.sl_limit(self.ptr))
        if math.isfinite(limit):
            where += f"; the largest value it takes here is {limit:.6g}"
        t = self.time()
        raise PlantError(rc, f"{self.name}_plant_{what} at t = {t:.6g} s: "
                         f"{ERRORS.get(rc, f'error {rc}')}{where}")

    def bad_index(self) -> int:
        return int(self.lib.sl_bad_index(self.ptr))

    def time(self) -> float:
        return float(self.lib.sl_time(self.ptr))

    @staticmethod
    def _arr(a) -> tuple[np.ndarray, object]:
        arr = np.ascontiguousarray(a, dtype=float)
        return arr, arr.ctypes.data_as(_DP)

    def default_settings(self) -> np.ndarray:
        s = self.zeros("s")
        self._fn("default_settings")(s.ctypes.data_as(_DP))
        return s

    def default_state(self) -> np.ndarray:
        z = self.zeros("z")
        self._fn("default_state")(z.ctypes.data_as(_DP))
        return z

    def init(self, t0: float, z0=None, settings=None) -> None:
        za = sa = None
        if z0 is not None:
            za, zp = self._arr(z0)
        if settings is not None:
            sa, sp = self._arr(settings)
        self.check(self._fn("init")(self.ptr, float(t0), zp if za is not None else None,
                                    sp if sa is not None else None), "init")

    def set_settings(self, s) -> None:
        arr, p = self._arr(s)
        self.check(self._fn("set_settings")(self.ptr, p), "set_settings")

    def apply_inputs(self) -> None:
        """set_inputs(self.u), without converting an array."""
        self.check(self._set_inputs(self.ptr, self._u_ptr), "set_inputs")

    def set_inputs(self, u) -> None:
        arr, p = self._arr(u)
        self.check(self._fn("set_inputs")(self.ptr, p), "set_inputs")

    def set_params(self, p_nominal) -> None:
        arr, p = self._arr(p_nominal)
        self.check(self._fn("set_params")(self.ptr, p), "set_params")

    def set_state(self, t: float, z) -> None:
        arr, p = self._arr(z)
        self.check(self._fn("set_state")(self.ptr, float(t), p), "set_state")

    def state(self) -> np.ndarray:
        """A copy of the state z."""
        self._get_state(self.ptr, self._z_ptr)
        return self._z.copy()

    def mass_flow(self) -> np.ndarray:
        """The liquid mass flow of every tank [kg/s, < 0 draining] held since the last update
        or step start (<name>_plant_mass_flow), in the order of the tanks."""
        mdot = np.zeros(len(self.names["z"]) - self.model.nx)
        self._fn("mass_flow")(self.ptr, mdot.ctypes.data_as(_DP))
        return mdot

    def step(self, dt: float) -> int:
        return self.check(self._fn("step")(self.ptr, float(dt)), "step")

    def advance(self, dt: float) -> int:
        return self.check(self._fn("advance")(self.ptr, float(dt)), "advance")

    def update(self) -> None:
        self.check(self._fn("update")(self.ptr), "update")

    def derivatives(self, t: float, z) -> np.ndarray:
        arr, p = self._arr(z)
        dz = self.zeros("z")
        self.check(self._fn("derivatives")(self.ptr, float(t), p, dz.ctypes.data_as(_DP)),
                   "derivatives")
        return dz

    def outputs(self) -> np.ndarray:
        """The outputs y at the current state (the plant's buffer: copy to keep them)."""
        self.check(self._outputs(self.ptr, self._y_ptr), "outputs")
        return self._y

    def event_indicators(self) -> np.ndarray:
        """Event indicators g at the current state (their names: self.names["g"])."""
        g = self.zeros("g")
        self.check(self._fn("event_indicators")(self.ptr, g.ctypes.data_as(_DP)),
                   "event_indicators")
        return g

    def set_hook(self, fn) -> None:
        """fn(t, x) -> 9 values (force_S, torque_S, gravity_N) added to the inputs at every
        stage and output evaluation; None removes it. An exception in fn stops the plant
        call with ERR_HOOK and is raised by `check`."""
        self.hook_error = None
        nx = self.model.nx
        if fn is None:
            self._hook = None
            ptr = None
        else:
            def call(_user, t, x, ext):
                try:
                    v = fn(t, np.ctypeslib.as_array(x, shape=(nx,)).copy())
                    for i in range(9):
                        ext[i] = float(v[i])
                    return 0
                except BaseException as exc:  # re-raised by the caller after the C returns
                    self.hook_error = exc
                    return -1

            self._hook = HOOK(call)
            ptr = ctypes.cast(self._hook, ctypes.c_void_p).value
        self._fn("set_hook")(self.ptr, ptr, None)
