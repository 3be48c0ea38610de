"""The fused RK4 step of the single-vehicle hot path, generated from a model's equations
(`sitl.model.dynamics.Equations`): the derivative text is written into each of the four
stages with the stage's names, the constants are literals, and the whole step is one
straight-line function over plain floats (no call, tuple or unpacking per stage). Every
expression is the one of the reference derivative, in the same order, so the step is
bit-identical to plain RK4 of `dynamics.compile_deriv` (`batch.reference_step`,
tests/test_model_fused.py).

Rotor model: each rotor speed a_i follows its command w_i with a first-order lag
(a_dot = (w - a) / tau). That ODE is linear and decoupled from the body, so RK4's stage
values have a closed form: a_k = w + (a - w) rho_k with x = h / tau and
rho_2 = 1 - x/2, rho_3 = 1 - x/2 + x^2/4, rho_4 = 1 - x + x^2/2 - x^3/4, and the step
ends at w + (a - w) (1 - x + x^2/2 - x^3/6 + x^4/24): exactly what RK4 on the full
system with the rotor states gives, without carrying them through the stages.

Thrust of rotor i at speed a: f = k_i a^2 with k_i = lambda_i C_T rho A r^2.
"""
from __future__ import annotations

import functools

from sitl.model.dynamics import Equations, build, identifiers, post_targets, rename

# rho_2, rho_3, rho_4, rho_end of x = h / tau (module doc)
_RHO = ("1.0 - 0.5 * x",
        "1.0 - 0.5 * x + 0.25 * x * x",
        "1.0 - x + 0.5 * x * x - 0.25 * x * x * x",
        "1.0 - x + x * x * (0.5 - x * (1.0 / 6.0 - x / 24.0))")
rotor_rho = build(f"def rotor_rho(x):\n    return ({', '.join(_RHO)})\n", "rotor_rho",
                  "rotor_rho")
rotor_rho.__doc__ = "Stage factors (rho_2, rho_3, rho_4, rho_end) for x = h / tau."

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


def source(eq: Equations, rotor: bool = True) -> str:
    """The text of the fused step `make_step` builds (see it with print)."""
    clash = identifiers(eq.body + eq.post) & (_RESERVED | {n + "_s" for n in eq.args})
    assert not clash, f"equation names clash with the step's: {clash}"
    read = identifiers(eq.body)
    more = "".join(f", {n}" for n in eq.inputs)   # held over the step (the wind)
    if rotor:
        head = (f"def step(s, h, tau, a1, a2, a3, a4, w1, w2, w3, w4, k1, k2, k3, k4{more}):",
                "xt = h / tau", *(f"rh{n} = {rename(t, {'x': 'xt'})}"
                                  for n, t in zip(("2", "3", "4", "n"), _RHO)),
                "e1, e2, e3, e4 = a1 - w1, a2 - w2, a3 - w3, a4 - w4")
    else:
        head = (f"def step(s, h, f1, f2, f3, f4{more}):",)
    src = [head[0] + "\n", _lines(f"{', '.join(eq.state)} = s", *head[1:], "hh = 0.5 * h")]
    if not rotor:
        src.append(_lines(_thrust(eq, None)))
    prev = None
    for k, hname, rho in (("A", None, None), ("B", "hh", "rh2"), ("C", "hh", "rh3"),
                          ("E", "h", "rh4")):
        if rotor and rho:
            src.append(_lines("b1, b2, b3, b4 = " + ", ".join(f"w{i} + e{i} * {rho}"
                                                              for i in _MOTOR)))
        if prev:
            src.append(_lines(*(f"{n}_s = {n} + {hname} * {prev}_{n}"
                                for n in eq.args if n in read)))
        if rotor:   # after the stage state: this order measured ~1 % faster
            src.append(_lines(_thrust(eq, "b" if rho else "a")))
        src.append(_lines(_stage(eq, k, prev is not None)))
        prev = k
    # s + h/6 (K1 + 2 (K2 + K3) + K4): assigned where the post-step reads it, else returned
    new = {n: f"{n} + h6 * (A_{n} + 2.0 * (B_{n} + C_{n}) + E_{n})" for n in eq.state}
    targets = post_targets(eq)
    post, out = _inline_last(eq.post, targets)
    src.append(_lines("h6 = h / 6.0", *(f"{n} = {new[n]}" for n in targets), post))
    state = f"({', '.join(out.get(n, n) if n in targets else new[n] for n in eq.state)})"
    if rotor:
        state = f"({state}, ({', '.join(f'w{i} + e{i} * rhn' for i in _MOTOR)}))"
    src.append(_lines(f"return {state}"))
    return "".join(src)


@functools.lru_cache(maxsize=64)
def make_step(eq: Equations, rotor: bool = True):
    """The fused RK4 step of ``eq`` over the state tuple s (``eq.state`` order) and h [s]:

    - rotor: ``step(s, h, tau, a1..a4, w1..w4, k1..k4) -> (s_new, (a1..a4)_new)`` with the
      rotor lag tau [s], rotor speeds a and commands w [rad/s], thrust gains k [N s^2/rad^2];
    - direct: ``step(s, h, f1..f4) -> s_new`` with constant thrusts f [N] over the step;

    then ``eq.inputs`` (the wind [m/s] N-W-Up of a ``wind=True`` model), held over the step.

    ``eq.post`` (renormalise, wrap) is applied at the end."""
    return build(source(eq, rotor), "step", f"rk4 {eq.name} {'rotor' if rotor else 'direct'}")

