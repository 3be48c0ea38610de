"""configs/default.yaml and the model's config entries: units, defaults, validation."""
import re

import pytest

from sitl.config import DEFAULT_CONFIG, ConfigError, load_config, read_yaml
from sitl.model.frames import Home
from sitl.model.plant import plant_from_config
from sitl.paramdefs import model as model_defs

MODEL_KEYS = [p for p in model_defs.PARAMS if p.section is not None]


def yaml_lines():
    """{dotted key: comment} from default.yaml (two-level mapping)."""
    out, section = {}, None
    for line in DEFAULT_CONFIG.read_text().splitlines():
        m = re.match(r"^(\w+):\s*(#.*)?$", line)
        if m:
            section = m.group(1)
            continue
        m = re.match(r"^  (\w+):\s*[^#]*?(#\s*(.*))?$", line)
        if m and section:
            out[f"{section}.{m.group(1)}"] = m.group(3) or ""
    return out


def test_every_model_key_is_in_default_yaml_with_its_unit():
    lines = yaml_lines()
    for p in MODEL_KEYS:
        assert p.key in lines, f"{p.key} missing from {DEFAULT_CONFIG}"
        unit = p.unit or "-"
        assert lines[p.key].startswith(f"[{unit}]"), f"{p.key}: comment must start with [{unit}]"


def test_default_yaml_values_are_the_declared_defaults():
    raw = read_yaml(DEFAULT_CONFIG)
    for p in MODEL_KEYS:
        value = raw[p.section][p.name]
        assert p.coerce(value) == pytest.approx(p.default, rel=1e-12) if p.kind == "float" \
            else p.coerce(value) == p.default, p.key


def test_default_config_is_table1():
    cfg = load_config()
    assert (cfg["vehicle.arm_length"], cfg["vehicle.mass"], cfg["vehicle.ixx"],
            cfg["vehicle.iyy"], cfg["vehicle.izz"], cfg["vehicle.d"], cfg["vehicle.g"]) == \
        (0.255, 0.5, 5.9e-3, 5.9e-3, 1.16e-3, 2.4e-3, 9.81)
    assert cfg["motor.f_max"] * 4 / (cfg["vehicle.mass"] * cfg["vehicle.g"]) == pytest.approx(2.0)
    assert cfg["physics.model"] == "full" and cfg["physics.rate_hz"] == 250
    assert cfg["physics.integrator"] == "rk2"   # docs/integrator.md
    quad = plant_from_config(cfg)
    assert quad.on_ground and quad.f_max == pytest.approx(2.4525)
    Home.from_config(cfg)


def write(tmp_path, text):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("text,key,reason", [
    ("vehicle:\n  masss: 1.0\n", "vehicle.masss", "unknown key"),
    ("vehicle:\n  mass: heavy\n", "vehicle.mass", "expected a number"),
    ("vehicle:\n  mass: -1\n", "vehicle.mass", "below the minimum"),
    ("motor:\n  f_max: 1.0e+9\n", "motor.f_max", "above the maximum"),
    ("physics:\n  model: fancy\n", "physics.model", "not one of"),
    ("physics:\n  rate_hz: 999.5\n", "physics.rate_hz", "expected an integer"),
    ("physics:\n  integrator: rk3\n", "physics.integrator", "not one of"),
    ("physics:\n  integrator: 4\n", "physics.integrator", "expected a string"),
    ("motor:\n  model: true\n", "motor.model", "expected a string"),
    ("vehicle:\n  k_t: .nan\n", "vehicle.k_t", "not finite"),
    ("vehicel:\n  mass: 1.0\n", "vehicel", "unknown section"),
    ("home:\n  home_lat: 95\n", "home.home_lat", "above the maximum"),
])
def test_bad_entries_name_file_key_and_reason(tmp_path, text, key, reason):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as e:
        load_config(path)
    assert e.value.file == str(path) and e.value.key == key and reason in e.value.reason
    assert str(path) in str(e.value) and key in str(e.value)


def test_inconsistent_rotor_coefficients_refused(tmp_path):
    path = write(tmp_path, "vehicle:\n  d: 0.01\n")
    cfg = load_config(path)  # each entry is in range ...
    with pytest.raises(ConfigError) as e:  # ... but C_Q r / C_T no longer equals d
        plant_from_config(cfg)
    assert e.value.key == "motor.c_q" and e.value.file == str(path)
    assert "vehicle.d" in e.value.reason and "1.25e-03" in e.value.reason.replace("0.00125", "1.25e-03")
    fixed = write(tmp_path, "vehicle:\n  d: 0.01\nmotor:\n  c_q: 0.00125\n")
    assert plant_from_config(load_config(fixed)).d == 0.01


@pytest.mark.parametrize("text,key", [
    ("vehicle:\n  ixy: 0.01\n", "vehicle.ixy"),                   # not positive definite
    ("vehicle:\n  izz: 0.02\n", "vehicle.izz"),                   # 5.9e-3 + 5.9e-3 < 0.02
    ("physics:\n  rate_hz: 100\nmotor:\n  time_constant: 0.004\n", "motor.time_constant"),
    ("vehicle:\n  k_r: 5.0\n", "vehicle.k_r"),                  # 5 / 1.16e-3 * 1 ms > 2
])
def test_impossible_airframe_refused(tmp_path, text, key):
    with pytest.raises(ConfigError) as e:
        plant_from_config(load_config(write(tmp_path, text)))
    assert e.value.key == key


def test_integrator_selectable_and_its_stability_checked(tmp_path):
    for model in ("full", "simplified"):
        for method in ("rk4", "rk2"):
            cfg = load_config(write(tmp_path, f"physics:\n  model: {model}\n"
                                              f"  integrator: {method}\n"))
            assert plant_from_config(cfg).integrator == method
    # dt / tau = 1.67: inside RK4's margin (2.0), outside the midpoint rule's (1.4)
    text = "physics:\n  rate_hz: 150\n  integrator: {}\nmotor:\n  time_constant: 0.004\n"
    plant_from_config(load_config(write(tmp_path, text.format("rk4"))))
    with pytest.raises(ConfigError) as e:
        plant_from_config(load_config(write(tmp_path, text.format("rk2"))))
    assert e.value.key == "motor.time_constant" and "RK2" in e.value.reason


def test_simplified_and_direct_selectable(tmp_path):
    cfg = load_config(write(tmp_path, "physics:\n  model: simplified\nmotor:\n  model: direct\n"))
    quad = plant_from_config(cfg)
    assert type(quad).__name__ == "SimplifiedQuadrotor" and not quad.rotor_model


def test_airframe_defaults_are_the_config_defaults():
    from sitl.model.airframe import Airframe
    assert Airframe() == Airframe.from_config(load_config())


def test_exponent_floats_without_dot_are_numbers(tmp_path):
    """PyYAML's YAML 1.1 resolver reads 1e-3 as a string; our loader must not."""
    from sitl.config import load_config
    f = tmp_path / "c.yaml"
    f.write_text("vehicle:\n  ixx: 6e-3\n  iyy: 6.0e-3\n")
    cfg = load_config(f)
    assert cfg["vehicle.ixx"] == 6e-3 and cfg["vehicle.iyy"] == 6e-3


@pytest.mark.parametrize("key", ["cg_x", "cg_y", "cg_z", "ixy", "ixz", "iyz"])
def test_simplified_model_refuses_what_eq52_drops(tmp_path, key):
    # eq. 52 assumes r_g = 0 and a diagonal inertia: a value it would drop is refused
    text = f"physics:\n  model: simplified\nvehicle:\n  {key}: 0.0001\n"
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as e:
        plant_from_config(load_config(path))
    assert e.value.key == f"vehicle.{key}" and e.value.file == str(path)
    assert "simplified" in e.value.reason and "physics.model: full" in e.value.reason
    full = write(tmp_path, text.replace("simplified", "full"))  # the full model takes it
    plant_from_config(load_config(full))


@pytest.mark.parametrize("text,key", [
    ("vehicle:\n  mass: 100\n", "motor.f_max"),              # thrust-to-weight 0.01
    ("motor:\n  f_max: 1.2\n", "motor.f_max"),               # 4.8 N < 0.5 kg x 9.81
    ("vehicle:\n  g: 0\n", "vehicle.g"),
])
def test_vehicle_that_cannot_fly_is_warned_about(tmp_path, text, key, capsys):
    from sitl.model.airframe import Airframe
    from sitl.run import Parser, add_run_parser, check_run_args
    path = write(tmp_path, text)
    assert [k for k, _ in Airframe.from_config(load_config(path)).warnings()] == [key]
    ap = Parser(prog="sitl")
    add_run_parser(ap.add_subparsers(dest="command"))
    cfg, err = check_run_args(ap.parse_args(["run", "--config", str(path), "--no-log"]))
    assert err is None and cfg is not None  # a warning, not a refusal
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sitl run: warning: config "), lines
    assert str(path) in lines[0] and key in lines[0]


def test_default_and_flyable_configs_give_no_warning():
    from sitl.model.airframe import Airframe
    assert Airframe.from_config(load_config()).warnings() == []
    assert Airframe(f_max=0.5 * 9.81 / 4.0).warnings() == []  # exactly hover at full thrust
