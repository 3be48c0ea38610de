"""The written vehicle interface (`sitl.api.VehicleView`): `Vehicle` implements every member,
and the MAVLink node, the flight log and the Zenoh publisher work on a vehicle seen through
that interface alone (`StrictView` raises on anything else). No sockets."""
import ast
import inspect
import math
import pathlib

import pytest
from pymavlink.dialects.v20 import common as mav

from sitl.api import BaroSample, BatteryReading, GpsSample, SensorView, VehicleView
from sitl.mavlink.streams import TABLE
from sitl.sensors import Sensors
from sitl.vehicle import Vehicle
from tests.mavlink_rig import VIEW_MEMBERS, Rig, StrictView, acks, of_type, texts

SITL = pathlib.Path(__file__).resolve().parent.parent / "sitl"
# The vehicle's parts, which the I/O layers must not reach past the interface for.
PARTS = {"commander", "failsafe", "battery", "model", "controller", "mixer", "noise",
         "_failsafe"}


def test_vehicle_implements_every_member_with_the_same_signature():
    for name in VIEW_MEMBERS:
        decl = inspect.getattr_static(VehicleView, name)
        impl = inspect.getattr_static(Vehicle, name, None)
        if isinstance(decl, property):
            # a read-only property: a property of Vehicle, or an attribute set in __init__
            assert isinstance(impl, property) or name in Vehicle.__init__.__code__.co_names, name
        else:
            assert callable(impl), name
            want = list(inspect.signature(decl).parameters)
            assert list(inspect.signature(impl).parameters) == want, name


def test_io_modules_name_no_vehicle_part():
    files = list((SITL / "mavlink").glob("*.py"))
    files += list((SITL / "telemetry").glob("*.py")) + [SITL / "app.py"]
    files += list((SITL / "web").glob("*.py"))
    for f in files:
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Attribute) and node.attr in PARTS:
                pytest.fail(f"{f.name}:{node.lineno}: .{node.attr} (use sitl.api.VehicleView)")
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                    and node.func.id in ("getattr", "hasattr") and len(node.args) >= 2
                    and isinstance(node.args[1], ast.Constant) and node.args[1].value in PARTS):
                pytest.fail(f"{f.name}:{node.lineno}: guard on a part a vehicle always has")


def test_sensors_implement_the_sensor_view():
    for name in (n for n in vars(SensorView) if not n.startswith("_")):
        want = list(inspect.signature(getattr(SensorView, name)).parameters)
        assert list(inspect.signature(getattr(Sensors, name)).parameters) == want, name


def test_samples_and_readings_are_records():
    v = Vehicle(Rig().cfg, instance=1)
    v.run_until(50_000)
    t_us, accel_frd, gyro_frd, mag_frd, baro_alt, hpa = v.sensors.imu()
    gps, baro, bat = v.sensors.gps(), v.sensors.baro(), v.battery_reading()
    assert isinstance(gps, GpsSample) and isinstance(baro, BaroSample)
    assert isinstance(bat, BatteryReading) and 0.0 <= bat.remaining <= 1.0
    assert t_us == baro.t_us == v.t_us and gps.t_us <= v.t_us   # a fix: when measured
    assert accel_frd[2] == pytest.approx(-v.cfg["vehicle.g"], abs=0.5)  # specific force
    assert abs(gyro_frd[0]) < 0.05 and len(mag_frd) == 3
    assert baro_alt == pytest.approx(v.state.alt_amsl, abs=1.0)
    assert math.isfinite(hpa) and 900.0 < hpa < 1013.25
    lat, lon, alt, pos_ned, v_ned = v.sensors.nav()                   # truth by default
    assert (lat, lon, alt, pos_ned, v_ned) == (v.state.lat_deg, v.state.lon_deg,
                                               v.state.alt_amsl, v.state.pos_ned, v.state.v_ned)
    assert v.sensors.attitude() == (v.state.euler, v.state.q_frd_ned, v.state.omega_frd)


def test_node_works_through_the_interface_alone():
    rig = Rig(instance=1, strict=True)
    v = rig.vehicle
    node = rig.node
    assert isinstance(node.vehicle, StrictView)
    rig.run(0.5)
    ok = mav.MAV_RESULT_ACCEPTED
    for d in TABLE:                                       # every builder, on request
        assert node.streams.build(d.name).get_type() == d.name
    v.params.set("SYS_FAILURE_EN", 1)
    steps = [
        (mav.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, 0, 0, 0, 5.0)),
        (mav.MAV_CMD_COMPONENT_ARM_DISARM, (1,)),
        (mav.MAV_CMD_DO_CHANGE_SPEED, (1, 3.0)),
        (mav.MAV_CMD_DO_SET_HOME, (1,)),
        (mav.MAV_CMD_GET_HOME_POSITION, ()),
        (mav.MAV_CMD_REQUEST_MESSAGE, (mav.MAVLINK_MSG_ID_BATTERY_STATUS,)),
        (mav.MAV_CMD_SET_MESSAGE_INTERVAL, (mav.MAVLINK_MSG_ID_ODOMETRY, 100_000)),
        (mav.MAV_CMD_INJECT_FAILURE, (101, 4, 2, 0.9, 0.2)),
    ]
    for cmd, p in steps:
        assert acks(rig.cmd(cmd, *p))[0].result == ok, cmd
    rig.send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, 8, 0, 0, 0, 3))
    rig.run(8.0)
    assert v.armed and v.mode.name == "HOLD"
    n, e, d = v.state.pos_ned
    for k in range(12):                                   # a setpoint stream at 20 Hz
        rig.send(mav.MAVLink_set_position_target_local_ned_message(
            0, rig.sysid, 1, mav.MAV_FRAME_LOCAL_NED, 0b1001_1111_1000, n, e, d,
            0, 0, 0, 0, 0, 0, 0, 0))
        if k == 6:
            r = rig.cmd(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6)
            assert acks(r)[0].result == ok, texts(r)
        rig.run(0.05)
    assert v.mode.name == "OFFBOARD"
    rig.send(mav.MAVLink_manual_control_message(rig.sysid, 0, 0, 500, 0, 0))
    rig.send(mav.MAVLink_set_mode_message(rig.sysid, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                          3 << 16))
    rig.run(0.5)
    assert v.mode.name == "POSCTL"
    rig.send(mav.MAVLink_param_request_read_message(rig.sysid, 1, b"MPC_XY_VEL_MAX", -1))
    rig.send(mav.MAVLink_param_set_message(rig.sysid, 1, b"MPC_XY_VEL_MAX", 7.0,
                                           mav.MAV_PARAM_TYPE_REAL32))
    assert acks(rig.cmd(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH))[0].result == ok
    rig.run(1.0)
    assert acks(rig.cmd(mav.MAV_CMD_DO_FLIGHTTERMINATION, 1))[0].result == ok
    rig.run(0.5)
    assert not v.armed
    sent = rig.all_sent()
    assert of_type(sent, "HIGHRES_IMU") and of_type(sent, "GPS_RAW_INT")
    assert node._errors == {} and node.streams.errors == 0


class _Pub:
    def __init__(self):
        self.payloads = []

    def put(self, payload):
        self.payloads.append(payload)

    def undeclare(self):
        pass


class _Session:
    def __init__(self):
        self.pubs = {}

    def declare_publisher(self, key, encoding=None):
        return self.pubs.setdefault(key, _Pub())


def test_logs_and_zenoh_work_through_the_interface_alone(tmp_path):
    from sitl.telemetry.flightlog import TruthCsv, read_truth
    from sitl.telemetry.zenoh_bridge import VehiclePublisher
    v = Vehicle(Rig().cfg, instance=1)
    view = StrictView(v)
    log = TruthCsv(tmp_path / "t.csv", view)
    session = _Session()
    pub = VehiclePublisher(session, view, 1_000_000)
    v.arm()
    v.run_until(200_000)
    log.sample()
    pub.poll()
    pub.pose()
    pub.motors()
    log.close()
    assert read_truth(tmp_path / "t.csv")["armed"] == [1.0]
    status = session.pubs["sitl/2/status"].payloads
    assert status and '"armed":true' in status[-1] and '"battery":{"remaining"' in status[-1]
    assert session.pubs["sitl/2/faults"].payloads and session.pubs["sitl/2/events"].payloads


def test_sensors_sit_between_model_and_control():
    """sitl/sensors imports no I/O library and nothing above the model (layer order
    params -> model -> sensors -> control -> commander -> vehicle -> mavlink/telemetry)."""
    from tests.import_rules import imported_modules
    allowed = ("sitl.api", "sitl.params", "sitl.model", "sitl.sensors")
    for f in (SITL / "sensors").glob("*.py"):
        for n in imported_modules(f):
            assert n.split(".")[0] not in ("asyncio", "pymavlink", "zenoh"), f"{f.name}: {n}"
            if n.split(".")[0] == "sitl":
                assert n.startswith(allowed), f"{f.name}: {n}"
