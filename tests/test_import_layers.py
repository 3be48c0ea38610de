"""The layers of sitl, lowest first, and the rule that keeps them: a module imports only
from its own layer or lower ones, and there is no import cycle anywhere in sitl/.

Every module must be declared in LAYERS (by its longest dotted prefix): a new module (or
package) fails here until it is given its place.
"""
from pathlib import Path

import pytest

from tests.import_rules import cycles, import_graph, imported_modules, package_modules

ROOT = Path(__file__).resolve().parent.parent / "sitl"

# (layer name, module prefixes), lowest first. One declaration of the order.
LAYERS = (
    ("base", ("sitl", "sitl.params", "sitl.paramdefs", "sitl.config", "sitl.readouts", "sitl.api",
              "sitl.lockstep")),
    ("model", ("sitl.model",)),
    ("sensors", ("sitl.sensors",)),
    ("control", ("sitl.control",)),
    ("commander", ("sitl.commander", "sitl.mission", "sitl.failsafe", "sitl.battery",
                   "sitl.failures", "sitl.failure_reactions",
                   "sitl.payload")),     # issue 11: camera, gimbal, spare outputs
    ("vehicle", ("sitl.vehicle",)),
    ("io", ("sitl.mavlink", "sitl.telemetry", "sitl.web")),   # sitl.web: the fault console
    ("app", ("sitl.app", "sitl.clock", "sitl.persist", "sitl.signing_state",
             "sitl.slots")),
    ("run", ("sitl.run_args", "sitl.run")),              # `sitl run`: arguments and the run of an App
    ("client", ("sitl.client",)),        # the MAVLink client library (api, frames, pymavlink)
    ("scenario", ("sitl.scenario",)),
    ("cli", ("sitl.cli", "sitl.__main__")),
)
RANK = {prefix: i for i, (_, prefixes) in enumerate(LAYERS) for prefix in prefixes}
# The core runs in any host (a batch job, a notebook): no event loop, no wire, no bus.
CORE_LAYERS = ("model", "sensors", "control", "commander")
CORE_FORBIDDEN = {"asyncio", "pymavlink", "zenoh"}

GRAPH = import_graph(ROOT)


def layer_of(module: str) -> int | None:
    """The rank of ``module`` in LAYERS by its longest declared prefix (the bare package
    name ``sitl`` stands for sitl/__init__.py only); None when undeclared."""
    parts = module.split(".")
    for k in range(len(parts), 1 if len(parts) > 1 else 0, -1):
        rank = RANK.get(".".join(parts[:k]))
        if rank is not None:
            return rank
    return None


def test_every_module_is_declared():
    unknown = [m for m in GRAPH if layer_of(m) is None]
    assert not unknown, (f"modules without a layer: {unknown}; declare each (or its package) "
                         f"in LAYERS of {Path(__file__).name}")


@pytest.mark.parametrize("module", sorted(GRAPH))
def test_no_upward_import(module):
    mine = layer_of(module)
    if mine is None:
        pytest.fail(f"{module} has no layer: declare it in LAYERS of {Path(__file__).name}")
    up = sorted(d for d in GRAPH[module] if (layer_of(d) or 0) > mine)
    assert not up, (f"{module} (layer {LAYERS[mine][0]}) imports from higher layers: "
                    + ", ".join(f"{d} ({LAYERS[layer_of(d)][0]})" for d in up))


def test_no_import_cycles():
    found = cycles(GRAPH)
    assert not found, "import cycles: " + "; ".join(" <-> ".join(c) for c in found)


@pytest.mark.parametrize("module", sorted(m for m in GRAPH
                                          if LAYERS[layer_of(m) or 0][0] in CORE_LAYERS))
def test_core_imports_no_io(module):
    bad = [n for n in imported_modules(package_modules(ROOT)[module])
           if n.split(".")[0] in CORE_FORBIDDEN]
    assert not bad, f"{module} is core ({', '.join(CORE_LAYERS)}) but imports {bad}"


def test_the_checks_can_fail():
    # a made-up graph with an upward import and a cycle: both rules must notice
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}
    assert cycles(g) == [["a", "b", "c"]]
    assert layer_of("sitl.model.physics") < layer_of("sitl.vehicle") < layer_of("sitl.cli")
    assert layer_of("sitl.sensors.imu") == RANK["sitl.sensors"]
    assert layer_of("sitl.newthing") is None
