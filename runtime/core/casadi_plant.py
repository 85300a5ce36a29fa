"""The whole vehicle as a CasADi function (generated/<name>/<name>_plant_xdot.casadi).

    plant = load("alina_like")
    zdot = plant.f(plant.z0, u, plant.p_nominal)      # casadi.Function (z, u, p) -> zdot
    y = plant.g(plant.z0, u, plant.p_nominal)         # outputs (z, u, p) -> y (y_names)
    plant.index("u", "throttle_main")

z: the C plant's state (model state, then liquid masses), u: the C plant's inputs (same names
and order as <name>_plant.h), p: the model parameters no tank table writes, then the laws'
parameters (generator/emit_casadi_plant.py documents each with its default). dz/dt equals
<name>_plant_derivatives (tests/test_casadi_plant.py).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from slosh.generator.paths import generated_dir
from slosh.runtime.core.model import ModelError

__all__ = ["CasadiPlant", "load"]


@dataclass(frozen=True)
class CasadiPlant:
    """A loaded plant function with the names of its vectors."""

    name: str
    folder: Path
    f: ca.Function  # (z, u, p) -> zdot
    z_names: tuple[str, ...]
    u_names: tuple[str, ...]
    p_names: tuple[str, ...]
    p_nominal: np.ndarray
    z0: np.ndarray
    g: ca.Function  # (z, u, p) -> y, the outputs named y_names
    y_names: tuple[str, ...]

    def index(self, kind: str, name: str) -> int:
        """Position of `name` in the vector `kind` ('z', 'u', 'p' or 'y')."""
        names = {"z": self.z_names, "u": self.u_names, "p": self.p_names,
                 "y": self.y_names}[kind]
        try:
            return names.index(name)
        except ValueError:
            raise ModelError(f"{self.name}: no {kind} named {name!r}") from None

    def params(self, **values: float) -> np.ndarray:
        """The nominal parameters with some set by name, e.g. params(laws_held=1.0)."""
        p = self.p_nominal.copy()
        for k, v in values.items():
            p[self.index("p", k)] = float(v)
        return p

    def u_zero(self) -> np.ndarray:
        return np.zeros(len(self.u_names))


def load(what: str | Path) -> CasadiPlant:
    """The plant function of a generated model, by vehicle name or generated folder."""
    path = Path(what)
    folder = path if path.is_dir() else generated_dir() / str(what)
    manifest_path = folder / "manifest.json"
    if not manifest_path.is_file():
        raise ModelError(f"{folder}: no generated model (run `python -m generator build`)")
    manifest = json.loads(manifest_path.read_text())
    info = manifest.get("plant_casadi")
    if info is None or not (folder / info["file"]).is_file():
        raise ModelError(f"{folder}: generated before the plant's CasADi function existed; "
                         "regenerate it with `python -m generator build`")
    f = ca.Function.load(str(folder / info["file"]))
    g = ca.Function.load(str(folder / info["outputs_file"]))
    return CasadiPlant(name=manifest["name"], folder=folder, f=f,
                       z_names=tuple(info["states"]), u_names=tuple(info["inputs"]),
                       p_names=tuple(info["params"]),
                       p_nominal=np.array(info["p_nominal"], dtype=float),
                       z0=np.array(info["z0"], dtype=float), g=g,
                       y_names=tuple(info["outputs"]))
