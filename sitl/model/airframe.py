"""Airframe constants (the paper's Table 1 plus what it leaves open) and the one motor table.

Frames: body F-L-U. The body origin O_B is the geometric centre where the arms meet;
motor positions are relative to O_B, the centre of gravity is at ``r_g`` from O_B.
Inertia is about the centre of gravity, in the sign convention of eq. 13.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from sitl.paramdefs.model import PARAMS as MODEL_PARAMS

# One motor table for the mixer and the physics ("+" frame, paper's numbering).
# (x / l, y / l, yaw-reaction sign): M1 front CW, M2 right CCW, M3 rear CW, M4 left CCW.
# A clockwise rotor (seen from above) pushes the body counter-clockwise: +d about +z_B.
MOTORS: tuple[tuple[float, float, float], ...] = (
    (1.0, 0.0, 1.0),
    (0.0, -1.0, -1.0),
    (-1.0, 0.0, 1.0),
    (0.0, 1.0, -1.0),
)

# Rows of B (u = B f, eq. 53/54) as (scale, per-motor factors) from the table: thrust,
# then the moment of a unit thrust d_i x e_z = (y_i, -x_i, 0) l and the drag torque s_i d.
# "l" and "d" name the arm length and the yaw-torque ratio; None is a unit row.
B_ROWS: tuple[tuple[str | None, tuple[float, ...]], ...] = (
    (None, tuple(1.0 for _ in MOTORS)),
    ("l", tuple(y for _, y, _ in MOTORS)),
    ("l", tuple(-x for x, _, _ in MOTORS)),
    ("d", tuple(s for _, _, s in MOTORS)),
)


def b_matrix(l: float, d: float) -> tuple[tuple[float, ...], ...]:
    """B of the motor table for arm length l [m] and yaw-torque ratio d [m] (rows)."""
    scale = {None: 1.0, "l": l, "d": d}
    return tuple(tuple(c * scale[k] for c in row) for k, row in B_ROWS)


def propulsion_source(l: float, d: float, f=("f1", "f2", "f3", "f4")) -> tuple[str, ...]:
    """Python expressions of (u_f [N], tau_p, tau_q, tau_r [N m]) of the thrusts named
    ``f``, generated from the motor table with l and d as literals. For the "+" table:
    ``f1 + f2 + f3 + f4, l * (f4 - f2), l * (f3 - f1), d * (f1 - f2 + f3 - f4)``."""
    scale = {"l": l, "d": d}
    return tuple(f"({float(scale[k])!r}) * ({_signed_sum(row, f)})" if k else _signed_sum(row, f)
                 for k, row in B_ROWS)


def _signed_sum(coef, names) -> str:
    """sum c_i n_i as text; +-1 factors as plain + and -, a positive term first."""
    if any(c not in (-1.0, 0.0, 1.0) for c in coef):
        return " + ".join(f"({float(c)!r}) * {n}" for c, n in zip(coef, names) if c)
    terms = [(c, n) for c, n in zip(coef, names) if c]
    first = next((i for i, (c, _) in enumerate(terms) if c > 0.0), None)
    if first is None:
        return "-(" + " + ".join(n for _, n in terms) + ")"
    terms.insert(0, terms.pop(first))
    return terms[0][1] + "".join((" + " if c > 0.0 else " - ") + n for c, n in terms[1:])


# Relative tolerance of the tie d = C_Q r / C_T between config entries.
D_TIE_RTOL = 1e-6
# Largest dt * (decay rate) accepted for a linear mode, per integrator
# (``physics.integrator``), with a margin below the real stability limit: RK4's is 2.785,
# the midpoint rule's 2.0 (|1 - x + x^2/2| <= 1).
STABLE = {"rk4": 2.0, "rk2": 1.4}

_DECLARED = {p.key: p.default for p in MODEL_PARAMS if p.section is not None}


def _default(key: str):
    """The declared default of a model config entry (one declaration per parameter)."""
    return _DECLARED[key]


@dataclass(frozen=True)
class Airframe:
    """Physical constants of one quadrotor. SI units; vectors in body F-L-U. Defaults are
    the declared config defaults (sitl/paramdefs/model.py)."""

    m: float = _default("vehicle.mass")             # [kg]
    g: float = _default("vehicle.g")                # [m/s^2]
    l: float = _default("vehicle.arm_length")       # [m] arm length
    d: float = _default("vehicle.d")                # [m] yaw torque / thrust of a rotor
    ixx: float = _default("vehicle.ixx")            # [kg m^2] about the CG
    iyy: float = _default("vehicle.iyy")            # [kg m^2]
    izz: float = _default("vehicle.izz")            # [kg m^2]
    ixy: float = _default("vehicle.ixy")            # [kg m^2] products, eq. 13 convention
    ixz: float = _default("vehicle.ixz")            # [kg m^2]
    iyz: float = _default("vehicle.iyz")            # [kg m^2]
    r_g: tuple[float, float, float] = (_default("vehicle.cg_x"), _default("vehicle.cg_y"),
                                       _default("vehicle.cg_z"))  # [m] CG offset from O_B
    k_t: float = _default("vehicle.k_t")            # [N s/m]
    k_r: float = _default("vehicle.k_r")            # [N m s/rad]
    f_max: float = _default("motor.f_max")          # [N] per motor
    rotor_model: bool = _default("motor.model") == "rotor"  # False: direct thrust form
    tau_motor: float = _default("motor.time_constant")  # [s] rotor speed lag
    c_t: float = _default("motor.c_t")              # [1]
    c_q: float = _default("motor.c_q")              # [1]
    radius: float = _default("motor.radius")        # [m]
    disc_area: float = _default("motor.disc_area")  # [m^2]
    rho: float = _default("motor.air_density")      # [kg/m^3]
    simplified: bool = _default("physics.model") == "simplified"

    @property
    def k_f(self) -> float:
        """Thrust per squared rotor speed, C_T rho A r^2 [N s^2/rad^2] (eq. 39)."""
        return self.c_t * self.rho * self.disc_area * self.radius ** 2

    @property
    def k_q(self) -> float:
        """Drag torque per squared rotor speed, C_Q rho A r^3 [N m s^2/rad^2] (eq. 43)."""
        return self.c_q * self.rho * self.disc_area * self.radius ** 3

    @property
    def omega_max(self) -> float:
        """Rotor speed giving f_max [rad/s]."""
        return math.sqrt(self.f_max / self.k_f)

    @property
    def inertia(self) -> tuple[tuple[float, ...], ...]:
        """Inertia tensor about the CG [kg m^2], body F-L-U (eq. 13)."""
        return ((self.ixx, -self.ixy, -self.ixz),
                (-self.ixy, self.iyy, -self.iyz),
                (-self.ixz, -self.iyz, self.izz))

    def problems(self, rate_hz: float | None = None,
                 integrator: str = "rk4") -> list[tuple[str, str]]:
        """Cross-entry inconsistencies as (config key, reason); empty when sound. With the
        integration rate [Hz], also the stability of the fastest linear modes under the
        ``integrator`` (rk4 | rk2)."""
        out: list[tuple[str, str]] = []
        if rate_hz:
            dt = 1.0 / rate_hz
            lim, name = STABLE[integrator], integrator.upper()
            # Real RK4 is stable for dt * lambda < 2.78, RK2 for < 2; keep a margin.
            if self.rotor_model and dt / self.tau_motor > lim:
                out.append(("motor.time_constant", f"{self.tau_motor:g} s is too short for "
                            f"the {rate_hz:g} Hz {name} step (needs >= {dt / lim:.3g} s)"))
            if dt * self.k_t / self.m > lim:
                out.append(("vehicle.k_t", f"drag {self.k_t:g} N s/m on {self.m:g} kg is too "
                            f"stiff for the {rate_hz:g} Hz {name} step"))
            i_min = min(self.ixx, self.iyy, self.izz)
            if dt * self.k_r / i_min > lim:
                out.append(("vehicle.k_r", f"rotational drag {self.k_r:g} N m s/rad on "
                            f"{i_min:g} kg m^2 is too stiff for the {rate_hz:g} Hz {name} step"))
        if self.simplified:  # eq. 52 has no CG offset and a diagonal inertia: refuse, not drop
            for key, value in (("vehicle.cg_x", self.r_g[0]), ("vehicle.cg_y", self.r_g[1]),
                               ("vehicle.cg_z", self.r_g[2]), ("vehicle.ixy", self.ixy),
                               ("vehicle.ixz", self.ixz), ("vehicle.iyz", self.iyz)):
                if value != 0.0:
                    out.append((key, f"{value:g} is not 0: physics.model simplified (eq. 52) "
                                "assumes the CG at the body origin and no products of inertia "
                                "(set it to 0, or use physics.model: full)"))
        tie = self.c_q * self.radius / self.c_t
        if abs(tie - self.d) > D_TIE_RTOL * self.d:
            want = self.d * self.c_t / self.radius
            out.append(("motor.c_q", f"C_Q r / C_T = {tie:.6g} m must equal vehicle.d = "
                        f"{self.d:.6g} m (set motor.c_q to {want:.6g})"))
        if not _positive_definite(self.inertia):
            out.append(("vehicle.ixy", "inertia tensor (ixx..iyz) is not positive definite"))
        else:
            a, b, c = sorted(_eigenvalues_sym(self.inertia))
            if c > a + b + 1e-12 * c:
                out.append(("vehicle.izz", "principal moments violate the triangle "
                            f"inequality ({a:.3g} + {b:.3g} < {c:.3g}): not a rigid body"))
        return out

    def warnings(self) -> list[tuple[str, str]]:
        """Entries that are valid but make a vehicle that cannot fly as configured, as
        (config key, reason): thrust-to-weight below 1, no gravity."""
        out: list[tuple[str, str]] = []
        if self.g == 0.0:
            out.append(("vehicle.g", "0 m/s^2: no gravity, the vehicle never comes down"))
        elif 4.0 * self.f_max < self.m * self.g:
            tw = 4.0 * self.f_max / (self.m * self.g)
            out.append(("motor.f_max", f"thrust-to-weight {tw:.2f} < 1: 4 x {self.f_max:g} N "
                        f"cannot lift vehicle.mass {self.m:g} kg at {self.g:g} m/s^2 "
                        "(it cannot take off)"))
        return out

    @classmethod
    def from_config(cls, cfg) -> "Airframe":
        """Build from a `sitl.config.Config`; raises ConfigError on a cross-entry conflict."""
        from sitl.config import ConfigError

        af = cls(
            m=cfg["vehicle.mass"], g=cfg["vehicle.g"], l=cfg["vehicle.arm_length"],
            d=cfg["vehicle.d"], ixx=cfg["vehicle.ixx"], iyy=cfg["vehicle.iyy"],
            izz=cfg["vehicle.izz"], ixy=cfg["vehicle.ixy"], ixz=cfg["vehicle.ixz"],
            iyz=cfg["vehicle.iyz"],
            r_g=(cfg["vehicle.cg_x"], cfg["vehicle.cg_y"], cfg["vehicle.cg_z"]),
            k_t=cfg["vehicle.k_t"], k_r=cfg["vehicle.k_r"], f_max=cfg["motor.f_max"],
            rotor_model=cfg["motor.model"] == "rotor", tau_motor=cfg["motor.time_constant"],
            c_t=cfg["motor.c_t"], c_q=cfg["motor.c_q"], radius=cfg["motor.radius"],
            disc_area=cfg["motor.disc_area"], rho=cfg["motor.air_density"],
            simplified=cfg["physics.model"] == "simplified",
        )
        for key, reason in af.problems(cfg["physics.rate_hz"], cfg["physics.integrator"]):
            raise ConfigError(cfg.path, key, reason)
        return af


def _positive_definite(a) -> bool:
    """Sylvester's criterion for a symmetric 3x3 matrix."""
    d1 = a[0][0]
    d2 = a[0][0] * a[1][1] - a[0][1] * a[1][0]
    return d1 > 0 and d2 > 0 and _det3(a) > 0


def _det3(a) -> float:
    return (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
            - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]))


def _eigenvalues_sym(a) -> tuple[float, float, float]:
    """Eigenvalues of a symmetric 3x3 matrix (closed form, trigonometric)."""
    p1 = a[0][1] ** 2 + a[0][2] ** 2 + a[1][2] ** 2
    tr = a[0][0] + a[1][1] + a[2][2]
    if p1 == 0.0:
        return (a[0][0], a[1][1], a[2][2])
    q = tr / 3.0
    p2 = (a[0][0] - q) ** 2 + (a[1][1] - q) ** 2 + (a[2][2] - q) ** 2 + 2.0 * p1
    p = math.sqrt(p2 / 6.0)
    b = [[(a[i][j] - (q if i == j else 0.0)) / p for j in range(3)] for i in range(3)]
    r = max(-1.0, min(1.0, _det3(b) / 2.0))
    phi = math.acos(r) / 3.0
    e1 = q + 2.0 * p * math.cos(phi)
    e3 = q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    return (e1, 3.0 * q - e1 - e3, e3)


def inverse3(a) -> tuple[tuple[float, ...], ...]:
    """Inverse of a 3x3 matrix (adjugate / determinant)."""
    det = _det3(a)
    c = [[0.0] * 3 for _ in range(3)]
    for i in range(3):
        for j in range(3):
            r = [k for k in range(3) if k != j]
            s = [k for k in range(3) if k != i]
            minor = a[r[0]][s[0]] * a[r[1]][s[1]] - a[r[0]][s[1]] * a[r[1]][s[0]]
            c[i][j] = (-1.0) ** (i + j) * minor / det
    return tuple(tuple(row) for row in c)
