"""Vehicle-file parser and validator: YAML text -> the frozen dataclasses of generator/spec.py.

Schema, units and rules: docs/vehicle-file.md. Frames and signs: docs/conventions.md.
Every user mistake raises VehicleError naming the file, the dotted field path, the offending
value and what was expected; no KeyError/TypeError/yaml error escapes for bad input.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from generator.schema import (
    IDENTIFIER_TEXT,
    InputError,
    Map,
    is_identifier,
    numbers,
    read_document,
    show,
)
from generator.spec import DrySpec, InitialState, Mat3, ModeSpec, TankSpec, VehicleSpec

MAX_MODES = 3
AXIS_TOL = 1e-6  # unit norm / orthogonality of the tank axes as written in the file
QUAT_TOL = 1e-6  # | |q| - 1 | accepted before normalising
EQ_TOL = 1e-6  # relative residual of the paper's equations (1) and (2)
INERTIA_TOL = 1e-9  # symmetry and triangle inequality, relative to the largest entry

# One error type for every user file; the old name stays for readers of vehicle code.
VehicleError = InputError

_IDENTITY: Mat3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

_TOP_KEYS = ("name", "description", "dry", "tanks", "initial")
_DRY_KEYS = ("mass", "com", "inertia")
_TANK_KEYS = (
    "name", "position", "x_axis", "y_axis", "fluid", "slosh_modes", "fixed", "modes", "liquid",
)
_FIXED_KEYS = ("mass", "height", "inertia")
_MODE_KEYS = ("mass", "length", "hinge_height", "initial_angles_deg", "initial_rates_deg_s")
_LIQUID_KEYS = ("mass", "com_height")
_INITIAL_KEYS = ("position", "quaternion", "velocity", "angular_rate_deg_s")


# --------------------------------------------------------------------------------------------
# The parts of a vehicle


def _inertia(node: Map, key: str) -> Mat3:
    """Dry inertia matrix: 3 numbers (diagonal) or a 3x3 list; symmetric, physical."""
    file, field, raw = node.file, node.field(key), node.get(key)
    if isinstance(raw, list) and len(raw) == 3 and all(isinstance(r, list) for r in raw):
        rows = [numbers(file, f"{field}[{i}]", r, 3) for i, r in enumerate(raw)]
    elif isinstance(raw, list) and len(raw) == 3 and not any(isinstance(r, list) for r in raw):
        d = numbers(file, field, raw, 3)
        rows = [tuple(d[i] if i == j else 0.0 for j in range(3)) for i in range(3)]
    else:
        node.fail(key, raw, "3 numbers (diagonal) or a 3x3 list of lists")
    scale = max(abs(v) for r in rows for v in r)
    for i, j in ((0, 1), (0, 2), (1, 2)):
        if abs(rows[i][j] - rows[j][i]) > INERTIA_TOL * scale:
            raise VehicleError(file, f"{field}[{i}][{j}]", show(rows[i][j]),
                               f"equal to {field}[{j}][{i}] = {rows[j][i]!r} "
                               "(an inertia matrix is symmetric)")
    # Store an exactly symmetric matrix, so downstream code can rely on it.
    sym = tuple(tuple((rows[i][j] + rows[j][i]) / 2 for j in range(3)) for i in range(3))
    moments = sorted(float(v) for v in np.linalg.eigvalsh(np.array(sym)))
    shown = ", ".join(f"{v:.6g}" for v in moments)
    if moments[0] <= 0.0:
        node.fail(key, raw, f"a positive-definite matrix (principal moments: {shown})")
    if moments[2] - (moments[0] + moments[1]) > INERTIA_TOL * moments[2]:
        node.fail(key, raw, "principal moments with each <= the sum of the other two, as for "
                  f"any real body (principal moments: {shown})")
    return sym


def _dry(node: Map) -> DrySpec:
    return DrySpec(
        mass=node.number("mass", positive=True),
        com=node.vec3("com"),
        inertia=_inertia(node, "inertia"),
    )


def _tank_axes(node: Map) -> Mat3:
    """dcm_ST (columns x_T, y_T, z_T in F_S) from the file's x_axis/y_axis, made orthonormal."""
    x = node.vec3("x_axis", (1.0, 0.0, 0.0))
    y = node.vec3("y_axis", (0.0, 1.0, 0.0))
    for key, v in (("x_axis", x), ("y_axis", y)):
        norm = math.sqrt(_dot(v, v))
        if abs(norm - 1.0) > AXIS_TOL:
            node.fail(key, list(v), f"a unit vector (norm within {AXIS_TOL:g} of 1; "
                      f"norm is {norm:.9g})")
    if abs(_dot(x, y)) > AXIS_TOL:
        node.fail("y_axis", list(y), f"a vector orthogonal to x_axis within {AXIS_TOL:g} "
                  f"(x_axis . y_axis = {_dot(x, y):.3g})")
    if x == (1.0, 0.0, 0.0) and y == (0.0, 1.0, 0.0):
        return _IDENTITY  # exact, so TankSpec.axis_aligned holds
    xn = _scale(x, 1.0 / math.sqrt(_dot(x, x)))
    yp = tuple(b - _dot(xn, y) * a for a, b in zip(xn, y, strict=True))
    yn = _scale(yp, 1.0 / math.sqrt(_dot(yp, yp)))
    zn = (xn[1] * yn[2] - xn[2] * yn[1], xn[2] * yn[0] - xn[0] * yn[2],
          xn[0] * yn[1] - xn[1] * yn[0])
    # Rows of a matrix whose columns are the axes; "+ 0.0" turns -0.0 into 0.0.
    return tuple((xn[i] + 0.0, yn[i] + 0.0, zn[i] + 0.0) for i in range(3))


def _dot(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    return sum(p * q for p, q in zip(a, b, strict=True))


def _scale(a: tuple[float, ...], s: float) -> tuple[float, ...]:
    return tuple(p * s for p in a)


def _mode(file: str, path: str, raw: Any) -> ModeSpec:
    node = Map(file, path, raw, _MODE_KEYS, required=("mass", "length", "hinge_height"))
    theta_y, theta_z = node.numbers("initial_angles_deg", 2, (0.0, 0.0))
    if not abs(theta_z) < 90.0:
        raise VehicleError(file, f"{node.field('initial_angles_deg')}[1]", show(theta_z),
                           "|theta_z| < 90 deg (the pendulum joint is singular at 90 deg)")
    rates = node.numbers("initial_rates_deg_s", 2, (0.0, 0.0))
    return ModeSpec(
        mass=node.number("mass", positive=True),
        length=node.number("length", positive=True),
        hinge_height=node.number("hinge_height"),
        initial_angles=(math.radians(theta_y), math.radians(theta_z)),
        initial_rates=(math.radians(rates[0]), math.radians(rates[1])),
    )


def _check_liquid(node: Map, m0: float, h0: float, modes: tuple[ModeSpec, ...]) -> None:
    """The stated whole liquid must match the model: paper eqs. (1) and (2)."""
    liquid = node.mapping("liquid", _LIQUID_KEYS, required=_LIQUID_KEYS)
    if liquid is None:
        return
    mass = liquid.number("mass", positive=True)
    com = liquid.number("com_height")
    model_mass = m0 + sum(m.mass for m in modes)
    residual = model_mass - mass
    if abs(residual) > EQ_TOL * mass:
        liquid.fail("mass", mass, f"fixed.mass + sum of mode masses = {model_mass!r} "
                    f"(paper eq. (1): m0 + sum m_i = m_liq); residual {residual:.3e} kg "
                    f"exceeds {EQ_TOL:g} relative")
    model_moment = m0 * h0 + sum(m.mass * (m.hinge_height - m.length) for m in modes)
    scale = max([abs(com), abs(h0), 1e-3]
                + [abs(m.hinge_height) for m in modes] + [m.length for m in modes])
    residual = model_moment - mass * com
    if abs(residual) > EQ_TOL * mass * scale:
        liquid.fail("com_height", com, f"(m0*h0 + sum m_i*(h_i - l_i))/m_liq = "
                    f"{model_moment / mass!r} (paper eq. (2)); residual {residual:.3e} kg m "
                    f"exceeds {EQ_TOL:g} relative")


def _tank(file: str, path: str, raw: Any) -> TankSpec:
    node = Map(file, path, raw, _TANK_KEYS,
                required=("name", "position", "fluid", "slosh_modes", "fixed"))
    name = node.identifier("name")
    position = node.vec3("position")
    dcm = _tank_axes(node)
    fluid = node.string("fluid")
    if not fluid.strip() or not fluid.isprintable():
        node.fail("fluid", fluid, "a non-empty one-line name")
    n_modes = node.integer("slosh_modes", 0, MAX_MODES)
    items = node.items("modes")
    if len(items) > MAX_MODES:
        raise VehicleError(file, node.field("modes"), f"{len(items)} modes",
                           f"at most {MAX_MODES} modes per tank")
    if len(items) != n_modes:
        node.fail("slosh_modes", n_modes,
                  f"the number of entries in modes ({len(items)})")
    fixed = Map(file, node.field("fixed"), node.get("fixed"), _FIXED_KEYS,
                 required=("mass", "height"))
    m0 = fixed.number("mass", nonnegative=True)
    h0 = fixed.number("height")
    i0 = fixed.numbers("inertia", 3, (0.0, 0.0, 0.0), nonnegative=True)
    modes = tuple(_mode(file, p, item) for p, item in items)
    _check_liquid(node, m0, h0, modes)
    return TankSpec(
        name=name, position=position, dcm_ST=dcm, fluid=fluid, fixed_mass=m0,
        fixed_height=h0, fixed_inertia=(i0[0], i0[1], i0[2]), modes=modes,
    )


def _check_tank_names(file: str, tanks: list[TankSpec]) -> None:
    for j, tank in enumerate(tanks):
        for i, other in enumerate(tanks[:j]):
            if tank.name == other.name:
                raise VehicleError(file, f"tanks[{j}].name", show(tank.name),
                                   f"a name not already used by tanks[{i}]")
            if tank.name.lower() == other.name.lower():
                raise VehicleError(file, f"tanks[{j}].name", show(tank.name),
                                   f"a name differing from tanks[{i}].name {other.name!r} in more "
                                   "than letter case (they would collide in generated C macros)")


def _initial(node: Map | None) -> InitialState:
    if node is None:
        return InitialState()
    q = node.numbers("quaternion", 4, (1.0, 0.0, 0.0, 0.0))
    norm = math.sqrt(sum(c * c for c in q))
    if abs(norm - 1.0) > QUAT_TOL:
        node.fail("quaternion", list(q), f"a unit quaternion (norm within {QUAT_TOL:g} of 1; "
                  f"norm is {norm:.9g})")
    rate = node.vec3("angular_rate_deg_s", (0.0, 0.0, 0.0))
    return InitialState(
        position=node.vec3("position", (0.0, 0.0, 0.0)),
        quaternion=(q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm),
        velocity=node.vec3("velocity", (0.0, 0.0, 0.0)),
        angular_rate=(math.radians(rate[0]), math.radians(rate[1]), math.radians(rate[2])),
    )


def load_vehicle(path: str | Path) -> VehicleSpec:
    """Read and validate a vehicle file; raise VehicleError for any problem in it."""
    file = str(path)
    path = Path(path)
    top = Map(file, "", read_document(path, file), _TOP_KEYS, required=("dry",))
    if top.get("name") is None and not is_identifier(path.stem):
        top.fail("name", path.stem, "a `name:` entry, since the file name is not "
                 + IDENTIFIER_TEXT)
    name = top.identifier("name", path.stem)
    dry_node = Map(file, "dry", top.get("dry"), _DRY_KEYS, required=_DRY_KEYS)
    tanks = [_tank(file, p, item) for p, item in top.items("tanks")]
    _check_tank_names(file, tanks)
    return VehicleSpec(
        name=name,
        source=file,
        dry=_dry(dry_node),
        tanks=tuple(tanks),
        initial=_initial(top.mapping("initial", _INITIAL_KEYS)),
        description=top.string("description", ""),
    )
