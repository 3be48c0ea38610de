"""The fused Runge-Kutta steps of the single-vehicle hot path, generated from a model's
equations (`sitl.model.dynamics.Equations`): classic RK4 (four stages, the default of the
model classes) and the midpoint rule RK2 (two stages, ``physics.integrator: rk2``). The
derivative text is written into each stage with the stage's names, the constants are
literals, and the whole step is one straight-line function over plain floats (no call,
tuple or unpacking per stage). Every expression is the one of the reference derivative, in
the same order, so each step is bit-identical to the same method applied plainly to
`dynamics.compile_deriv` (`batch.reference_step`, tests/test_model_fused.py). A method is
a row of `METHODS` (stages, their step fractions, the weights, the rotor factors).

Rotor model: each rotor speed a_i follows its command w_i with a first-order lag
(a_dot = (w - a) / tau). That ODE is linear and decoupled from the body, so the stage
values of a Runge-Kutta method have a closed form: a_k = w + (a - w) rho_k with
x = h / tau. RK4: rho_2 = 1 - x/2, rho_3 = 1 - x/2 + x^2/4, rho_4 = 1 - x + x^2/2 - x^3/4,
and the step ends at w + (a - w) (1 - x + x^2/2 - x^3/6 + x^4/24). RK2: rho_2 = 1 - x/2,
end 1 - x + x^2/2. Exactly what the method on the full system with the rotor states gives
(up to rounding: the factors are evaluated once, not stage by stage), without carrying
them through the stages.

Thrust of rotor i at speed a: f = k_i a^2 with k_i = lambda_i C_T rho A r^2.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

from sitl.model.dynamics import Equations, build, identifiers, post_targets, rename


@dataclass(frozen=True)
class Method:
    """An explicit Runge-Kutta method as the generator writes it. ``stages``: (name, the
    step fraction of the stage state from the previous stage's rates: ``"hh"`` = h/2,
    ``"h"``, None for the first stage); ``rho``: the rotor factor of each stage after the
    first, then the one of the step's end, as expressions of x = h / tau (module doc);
    ``new``: the new state entry ``{n}`` of the stage rates; ``consts``: lines it needs."""

    name: str
    stages: tuple[tuple[str, str | None], ...]
    rho: tuple[str, ...]
    new: str
    consts: tuple[str, ...] = ()


METHODS = {
    # s + h/6 (K1 + 2 (K2 + K3) + K4)
    "rk4": Method("rk4", (("A", None), ("B", "hh"), ("C", "hh"), ("E", "h")),
                  ("1.0 - 0.5 * x",
                   "1.0 - 0.5 * x + 0.25 * x * x",
                   "1.0 - x + 0.5 * x * x - 0.25 * x * x * x",
                   "1.0 - x + x * x * (0.5 - x * (1.0 / 6.0 - x / 24.0))"),
                  "{n} + h6 * (A_{n} + 2.0 * (B_{n} + C_{n}) + E_{n})", ("h6 = h / 6.0",)),
    # the midpoint rule: s + h K2, K2 the rates at s + h/2 K1
    "rk2": Method("rk2", (("A", None), ("B", "hh")),
                  ("1.0 - 0.5 * x", "1.0 - x + 0.5 * x * x"), "{n} + h * B_{n}"),
}
INTEGRATORS = tuple(METHODS)   # the values of ``physics.integrator``


@functools.lru_cache(maxsize=None)
def rotor_factors(method: str = "rk4"):
    """``f(x) -> (rho_2, ..., rho_end)``: the rotor stage factors of ``method`` for
    x = h / tau (module doc); the last is the step's end."""
    m = METHODS[method]
    fn = build(f"def rotor_rho(x):\n    return ({', '.join(m.rho)},)\n", "rotor_rho",
               f"rotor factors {method}")
    fn.__doc__ = f"Rotor stage factors ({method}) for x = h / tau, the step's end last."
    return fn


_MOTOR = ("1", "2", "3", "4")
# names of the step itself, which the equations must not use
_RESERVED = ({"s", "h", "hh", "h6", "tau", "xt", "rh2", "rh3", "rh4", "rhn"}
             | {f"{c}{i}" for c in "aewkbf" for i in _MOTOR})


def _stage(eq: Equations, k: str, staged: bool) -> str:
    """The derivative text with its rates named k_<n>, reading the stage state n_s."""
    names = {"d_" + n: f"{k}_{n}" for n in eq.state}
    if staged:
        names.update({n: n + "_s" for n in eq.args})
    return rename(eq.body, names)


def _lines(*texts: str) -> str:
    return "".join(f"    {line}\n" for t in texts for line in t.splitlines())


def _thrust(eq: Equations, speed: str | None) -> str:
    """Rotor thrusts f_i = k_i b_i^2 at the stage speeds b (unless direct), then the
    propulsion (fz, tx, ty, tz) from the motor table."""
    out = ""
    if speed:
        out = "f1, f2, f3, f4 = " + ", ".join(f"k{i} * {speed}{i} * {speed}{i}" for i in _MOTOR)
        out += "\n"
    return out + "fz, tx, ty, tz = " + ", ".join(eq.thrust)


def _inline_last(post: str, targets) -> tuple[str, dict[str, str]]:
    """Post-step lines ``n = expr`` that give a target its final value and are read by no
    later line move into the returned tuple (one store and load fewer each)."""
    lines, out, keep = post.splitlines(), {}, []
    for i, line in enumerate(lines):
        name, _, expr = (part.strip() for part in line.partition("="))
        if name in targets and name not in identifiers("\n".join(lines[i + 1:])):
            out[name] = expr
        else:
            keep.append(line)
    return "\n".join(keep), out


def _live(lines: list[str]) -> list[str]:
    """Straight-line ``targets = expr`` lines (the last one ``return ...``) without those
    whose targets no later line reads: the midpoint rule's first stage computes rates it
    never uses (of x, y, z). Dropping them changes no value."""
    live, keep = identifiers(lines[-1]), [lines[-1]]
    for line in reversed(lines[:-1]):
        lhs, eq, rhs = line.partition(" = ")
        assert eq and "=" not in lhs + rhs.replace("==", ""), f"not an assignment: {line}"
        names = identifiers(lhs)
        if names & live:
            live = (live - names) | identifiers(rhs)
            keep.append(line)
    return keep[::-1]


def source(eq: Equations, rotor: bool = True, method: str = "rk4") -> str:
    """The text of the fused step `make_step` builds (see it with print)."""
    m = METHODS[method]
    clash = identifiers(eq.body + eq.post) & (_RESERVED | {n + "_s" for n in eq.args})
    assert not clash, f"equation names clash with the step's: {clash}"
    read = identifiers(eq.body)
    more = "".join(f", {n}" for n in eq.inputs)   # held over the step (the wind)
    rhos = [f"rh{k + 2}" for k in range(len(m.stages) - 1)] + ["rhn"]
    if rotor:
        head = (f"def step(s, h, tau, a1, a2, a3, a4, w1, w2, w3, w4, k1, k2, k3, k4{more}):",
                "xt = h / tau", *(f"{n} = {rename(t, {'x': 'xt'})}" for n, t in zip(rhos, m.rho)),
                "e1, e2, e3, e4 = a1 - w1, a2 - w2, a3 - w3, a4 - w4")
    else:
        head = (f"def step(s, h, f1, f2, f3, f4{more}):",)
    src = [f"{', '.join(eq.state)} = s", *head[1:], "hh = 0.5 * h"]
    if not rotor:
        src.append(_thrust(eq, None))
    prev = None
    for (k, hname), rho in zip(m.stages, [None] + rhos):
        if rotor and rho:
            src.append("b1, b2, b3, b4 = " + ", ".join(f"w{i} + e{i} * {rho}" for i in _MOTOR))
        if prev:
            src.extend(f"{n}_s = {n} + {hname} * {prev}_{n}" for n in eq.args if n in read)
        if rotor:   # after the stage state: this order measured ~1 % faster
            src.append(_thrust(eq, "b" if rho else "a"))
        src.append(_stage(eq, k, prev is not None))
        prev = k
    # the new state: assigned where the post-step reads it, else returned
    new = {n: m.new.format(n=n) for n in eq.state}
    targets = post_targets(eq)
    post, out = _inline_last(eq.post, targets)
    src.extend((*m.consts, *(f"{n} = {new[n]}" for n in targets), post))
    state = f"({', '.join(out.get(n, n) if n in targets else new[n] for n in eq.state)})"
    if rotor:
        state = f"({state}, ({', '.join(f'w{i} + e{i} * rhn' for i in _MOTOR)}))"
    lines = [line for t in src for line in t.splitlines()] + [f"return {state}"]
    return head[0] + "\n" + _lines(*_live(lines))


def make_step(eq: Equations, rotor: bool = True, method: str = "rk4"):
    """The fused step of ``eq`` by ``method`` (a key of `METHODS`: ``"rk4"``, ``"rk2"``)
    over the state tuple s (``eq.state`` order) and h [s]:

    - rotor: ``step(s, h, tau, a1..a4, w1..w4, k1..k4) -> (s_new, (a1..a4)_new)`` with the
      rotor lag tau [s], rotor speeds a and commands w [rad/s], thrust gains k [N s^2/rad^2];
    - direct: ``step(s, h, f1..f4) -> s_new`` with constant thrusts f [N] over the step;

    then ``eq.inputs`` (the wind [m/s] N-W-Up of a ``wind=True`` model), held over the step.

    ``eq.post`` (renormalise, wrap) is applied at the end."""
    return _make(eq, bool(rotor), method)


@functools.lru_cache(maxsize=64)
def _make(eq: Equations, rotor: bool, method: str):
    """`make_step`, cached on positional arguments (one function per model and method)."""
    return build(source(eq, rotor, method), "step",
                 f"{method} {eq.name} {'rotor' if rotor else 'direct'}")
