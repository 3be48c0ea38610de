"""Partial motor loss in hover (SIM_MOTn_LAMBDA): recoverable above 1/(thrust-to-weight),
and yaw authority lost (and reported) below it (MODEL.md item 10)."""
import math

from tests.flight_helpers import hover_at, kinds, run_for


def _fault_run(lam, seconds):
    v = hover_at(10.0)
    yaw0 = v.state.euler[2]
    v.params.set("SIM_MOT1_LAMBDA", lam)
    tr = []
    run_for(v, seconds, lambda v: tr.append((v.t_us, v.state.pos_ned, v.state.euler[2])))
    return v, yaw0, tr


def test_lambda_0_7_in_hover_recovers():
    v, yaw0, tr = _fault_run(0.7, 6.0)
    t0 = tr[0][0]
    dip = max(p[2] + 10.0 for _, p, _ in tr)
    err = [(t, math.sqrt(p[0] ** 2 + p[1] ** 2 + (p[2] + 10.0) ** 2)) for t, p, _ in tr]
    t_back = max((t for t, e in err if e >= 0.2), default=t0)
    head = max(abs(math.degrees(math.remainder(y - yaw0, 2 * math.pi))) for _, _, y in tr)
    print(f"lambda1=0.7: dip {dip:.3f} m, max position error {max(e for _, e in err):.3f} m, "
          f"back under 0.2 m after {(t_back - t0) / 1e6:.2f} s, heading deviation {head:.1f} deg")
    assert dip < 0.5
    assert (t_back - t0) / 1e6 < 3.0
    assert head < 10.0
    ev = kinds(v, "fault")
    assert ev and ev[0].text == "motor 1 effectiveness 0.70" and ev[0].data["motor"] == 1
    assert v.model.lam[0] == 0.7
    assert not any("yaw authority" in e.text for e in ev)
    v.params.set("SIM_MOT1_LAMBDA", 1.0)
    run_for(v, 0.05)
    assert kinds(v, "fault")[-1].text == "motor 1 effectiveness cleared"


def test_lambda_below_bound_loses_yaw_and_reports_it():
    # thrust-to-weight 2: lambda_1 = 0.4 < 0.5 cannot hold yaw with the attitude
    v, yaw0, tr = _fault_run(0.4, 10.0)
    tw = 4 * v.model.f_max / (v.model.m * v.model.g)
    assert 0.4 < 1.0 / tw
    lost = [e for e in kinds(v, "fault") if "yaw authority lost" in e.text]
    assert lost and lost[0].text == "motor 1 saturated: yaw authority lost"
    assert lost[0].severity.name == "CRITICAL"
    # the physically expected outcome: the vehicle spins up in yaw, motor 1 pinned at f_max,
    # but thrust and attitude (hence position) are still held
    r = v.state.omega_frd[2]
    print(f"lambda1=0.4: yaw rate {r:.2f} rad/s, f_cmd {tuple(round(f, 2) for f in v.state.f_cmd)}, "
          f"pos {tuple(round(p, 2) for p in v.state.pos_ned)}")
    assert abs(r) > 1.0
    assert v.state.f_cmd[0] >= 0.999 * v.model.f_max
    x, y, z = v.state.pos_ned
    assert abs(z + 10.0) < 1.0 and math.hypot(x, y) < 2.0
    assert max(abs(v.state.euler[0]), abs(v.state.euler[1])) < math.radians(20)
    # healed: yaw control comes back and is reported
    v.params.set("SIM_MOT1_LAMBDA", 1.0)
    run_for(v, 4.0)
    assert kinds(v, "fault")[-1].text == "yaw authority regained"
    assert abs(v.state.omega_frd[2]) < 0.3
    assert abs(math.remainder(v.state.euler[2] - yaw0, 2 * math.pi)) < math.radians(10)
