"""The athena_twin node as a real process over Fast DDS, each test module in its own domain.

Every wait has a deadline; nothing sleeps a fixed time, and nothing asserts
wall-clock speed (a real-time factor band, a lag bound or "no overrun" fails on
a loaded machine without saying anything about the twin): timing is checked
on model time, from the stamps the node gives its outputs (its recorded bag)
and the accounting of its ``/diagnostics``.  Physics references (model.md §7):
a velocity step V at the top of the cable sends ΔF = (w/g)·V·C, doubled at the
stuck tool one travel time L/C later; an angular-speed step ω sends
ΔT = ρ·J·C_s·ω, doubled at the stuck bit.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from domain_coordinator import domain_id

from athena_ros import bag as bags
from athena_ros.model import si
from athena_ros.model.config import STEEL
from athena_ros.ros.testing import RosPeer, TwinProcess, diagnostic_level, diagnostic_values
from athena_ros.twin import topics
from athena_ros.twin.core import NS

pytestmark = pytest.mark.ros

ROOT = Path(__file__).parents[1]
SCENARIOS = ROOT / "test" / "data" / "bags" / "scenarios"
STARTUP = 60.0  # s: engine build and DDS discovery on a loaded 2-core machine

CABLE_MASS = 0.321 * si.POUND_FORCE / si.FOOT / si.STANDARD_GRAVITY  # kg/m
CABLE_EA = 1.0 / (0.770 * si.FOOT / (1000 * si.FOOT) / (1000 * si.POUND_FORCE))  # N
CABLE_C = math.sqrt(CABLE_EA / CABLE_MASS)  # m/s, ≈ 3478 (11,410 ft/s)
PICKUP = 300 * si.FOOT / si.MINUTE
DELTA_F = CABLE_MASS * PICKUP * CABLE_C  # N, ≈ 2532 (570 lbf)
CABLE_LENGTH = 11414 * si.FOOT
#: Output sample spacing of the twins below (publish_rate 100 Hz), s of model time.
SAMPLE = 0.01


@pytest.fixture
def domain() -> Iterator[int]:
    """A ROS domain of this test alone (domain_coordinator reserves it across processes)."""
    with domain_id() as free:
        yield int(free)


def _params_file(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "params.yaml"
    path.write_text("athena_twin:\n  ros__parameters:\n" + body)
    return path


@pytest.mark.parametrize(
    ("body", "expect"),
    [
        ("    dt: 0.5\n", "dt"),
        ("    publish_rate: -3.0\n", "publish_rate"),
        ("    input_timeout: \"soon\"\n", "input_timeout"),
        ("    scenario: /no/such/well.yaml\n", "no such scenario file"),
    ],
)
def test_bad_parameters_stop_the_node_with_exit_2(domain: int, tmp_path: Path, body: str, expect: str) -> None:
    scenario = f"    scenario: {SCENARIOS / 'cable_pickup.yaml'}\n" if "scenario" not in body else ""
    params = _params_file(tmp_path, scenario + body + "    record: false\n")
    twin = TwinProcess(domain, {}, params_file=params, log=tmp_path / "twin.log")
    rc = twin.wait(timeout=STARTUP)
    assert rc == 2, twin.output()
    assert expect in twin.output()


@pytest.fixture(scope="module")
def pickup(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[TwinProcess, RosPeer]]:
    """One twin on the cable pickup well (wall time) in a domain of its own, and a peer listening to it."""
    with domain_id() as free:
        yield from _pickup(int(free), tmp_path_factory.mktemp("pickup"))


def _pickup(domain: int, tmp: Path) -> Iterator[tuple[TwinProcess, RosPeer]]:
    params = _params_file(
        tmp,
        f"    scenario: {SCENARIOS / 'cable_pickup.yaml'}\n    dt: 0.001\n    publish_rate: 100.0\n"
        f"    record: true\n    record_dir: {tmp}\n    max_lag: 0.5\n",
    )
    with TwinProcess(domain, {}, params_file=params, log=tmp / "twin.log") as twin, RosPeer(domain) as peer:
        for spec in (topics.DOWNHOLE_TENSION, topics.HOOKLOAD_PREDICTED, topics.ALARMS, topics.DIAGNOSTICS,
                     topics.STRING_MD):
            peer.subscribe(spec)
        peer.wait_for_subscribers([topics.WINCH_VELOCITY], STARTUP)
        peer.wait_until(lambda: len(peer.received[topics.STRING_MD.name]) > 0, STARTUP, "string/md")
        yield twin, peer
        assert twin.running, twin.output()


def test_parameters_come_from_the_yaml_and_runtime_changes_are_checked(
    pickup: tuple[TwinProcess, RosPeer],
) -> None:
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    _, peer = pickup
    client = AsyncParameterClient(peer.node, "athena_twin")
    assert client.wait_for_services(timeout_sec=STARTUP)

    def call(future):  # type: ignore[no-untyped-def]
        peer.wait_until(future.done, 10.0, "a parameter service reply")
        return future.result()

    got = call(client.get_parameters(["publish_rate", "dt", "max_lag", "record"]))
    assert [v.double_value for v in got.values[:3]] == [100.0, 0.001, 0.5]
    assert got.values[3].bool_value is True
    described = call(client.describe_parameters(["dt", "publish_rate"])).descriptors
    assert described[0].read_only is True
    assert (described[1].floating_point_range[0].from_value, described[1].floating_point_range[0].to_value) == (
        0.1, 1000.0)
    results = call(client.set_parameters([
        Parameter("publish_rate", value=5000.0),
        Parameter("dt", value=0.002),
        Parameter("input_timeout", value=2.0),
    ])).results
    assert [r.successful for r in results] == [False, False, True]
    assert "read-only" in results[1].reason or "read only" in results[1].reason.lower()


def test_nan_input_is_rejected_and_reported(pickup: tuple[TwinProcess, RosPeer]) -> None:
    _, peer = pickup
    diagnostics = peer.received[topics.DIAGNOSTICS.name]
    alarms = peer.received[topics.ALARMS.name]
    name = "athena_twin: input surface/winch/velocity"

    def rejected() -> int:
        values = diagnostic_values(diagnostics[-1][1], name) if diagnostics else None
        return int(values["rejected"]) if values else 0

    peer.publish_float(topics.WINCH_VELOCITY, math.nan)
    peer.publish_float(topics.WINCH_VELOCITY, math.inf)
    peer.wait_until(lambda: rejected() >= 2, 15.0, "diagnostics to count 2 rejected velocities")
    assert diagnostic_level(diagnostics[-1][1], name) == 1
    assert any(m.data.startswith("ALARM INPUT REJECTED surface/winch/velocity") for _, m in alarms)
    values = diagnostic_values(diagnostics[-1][1], name)
    assert values is not None and values["received"] == "0" and values["value"] == "none"


TIMING_FIELDS = ("real_time_factor", "wall_real_time_factor", "cpu_share", "window_s", "window_clock_s",
                 "window_skipped_s", "tick_rate_hz", "lag_s", "lag_max_s", "lag_p99_s", "model_time_s",
                 "skipped_time_s", "step_cost_us", "input_delay_s")


def _timing(msg) -> dict[str, str]:  # type: ignore[no-untyped-def]
    values = diagnostic_values(msg, "athena_twin: timing")
    assert values is not None
    return values


def _stamp_s(msg) -> float:  # type: ignore[no-untyped-def]
    return (msg.header.stamp.sec * NS + msg.header.stamp.nanosec) / NS


def assert_model_time_accounted(before, after) -> float:  # type: ignore[no-untyped-def]
    """Between two /diagnostics: the clock advanced (header stamps) by exactly the model time stepped +
    the time skipped + the change of lag (docs/ros.md "Time": model time is never dropped silently),
    to the 1 µs the fields are printed with.  Returns the model time stepped, s."""
    a, b = _timing(before), _timing(after)
    clock = _stamp_s(after) - _stamp_s(before)
    model = float(b["model_time_s"]) - float(a["model_time_s"])
    skipped = float(b["skipped_time_s"]) - float(a["skipped_time_s"])
    lag = float(b["lag_s"]) - float(a["lag_s"])
    assert clock > 0
    assert model + skipped + lag == pytest.approx(clock, abs=4e-6)
    return model


def test_diagnostics_carry_the_timing_fields_and_account_for_model_time(pickup: tuple[TwinProcess, RosPeer]) -> None:
    """The timing status has every field, finite; whatever the machine's load, the clock time between two
    diagnostics is the model time stepped + skipped + the change of lag, and the model advanced."""
    _, peer = pickup
    diagnostics = peer.received[topics.DIAGNOSTICS.name]
    count = len(diagnostics)
    peer.wait_until(lambda: len(diagnostics) >= count + 2, 15.0, "two more /diagnostics messages")
    timing = _timing(diagnostics[-1][1])
    for key in TIMING_FIELDS:
        assert math.isfinite(float(timing[key])), key
    assert int(timing["overruns"]) >= 0 and float(timing["skipped_time_s"]) >= 0.0
    assert float(timing["input_delay_s"]) == 0.05  # the default (params.py)
    assert float(timing["cpu_share"]) > 0.0 and float(timing["tick_rate_hz"]) > 0.0
    stamps = [_stamp_s(m) for _, m in diagnostics[count - 1:]]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    assert assert_model_time_accounted(diagnostics[-2][1], diagnostics[-1][1]) > 0.0


def test_input_bursts_and_gaps_keep_model_time_locked_to_the_clock(pickup: tuple[TwinProcess, RosPeer]) -> None:
    """Bursts of 300 messages at once and 2.5 s gaps: the node keeps taking them (received + rejected +
    dropped counts them all), the model goes on stepping, every diagnostics window accounts for its
    clock time (stepped + skipped + lag), and the gaps raise the stale alarm."""
    _, peer = pickup
    diagnostics = peer.received[topics.DIAGNOSTICS.name]
    name = "athena_twin: input surface/winch/velocity"

    def counted() -> int:
        values = diagnostic_values(diagnostics[-1][1], name) if diagnostics else None
        return sum(int(values[k]) for k in ("received", "rejected", "dropped")) if values else 0

    first = len(diagnostics)
    peer.wait_until(lambda: len(diagnostics) > first, 15.0, "a /diagnostics before the bursts")
    before, start = counted(), len(diagnostics) - 1
    sent = 0
    for _ in range(2):
        for _ in range(300):
            peer.publish_float(topics.WINCH_VELOCITY, -0.1)
            sent += 1
        gap_end = time.monotonic() + 2.5  # longer than input_timeout (1 s; 2 s after the parameter test)
        peer.wait_until(lambda: time.monotonic() > gap_end, 5.0, "the end of a gap")  # noqa: B023
    markers = [0]

    def marker() -> None:  # a loss at the end of a burst shows only when a later message arrives
        peer.publish_float(topics.WINCH_VELOCITY, -0.1)
        markers[0] += 1

    peer.wait_until(lambda: counted() - before >= sent + 1, 30.0, "every burst message accounted for",
                    every=marker, period=0.5)
    assert sent + 1 <= counted() - before <= sent + markers[0]
    windows = [m for _, m in diagnostics[start:]]
    stepped = sum(assert_model_time_accounted(a, b) for a, b in zip(windows, windows[1:], strict=False))
    assert stepped > 0.0
    stale = [m.data for _, m in peer.received[topics.ALARMS.name] if "STALE INPUT surface/winch/velocity" in m.data]
    assert stale and stale[0].startswith("ALARM STALE INPUT surface/winch/velocity: WARN"), [m.data for _, m in peer.received[topics.ALARMS.name]]


def _float(value: float):  # type: ignore[no-untyped-def]
    from std_msgs.msg import Float64

    return Float64(data=float(value))


def _bag_series(record_dir: Path, spec: topics.TopicSpec) -> list[tuple[float, float]]:
    """(model time s, value) of a scalar output in the one bag the twin recorded into ``record_dir``."""
    found = [p for p in record_dir.iterdir() if p.is_dir()]
    assert len(found) == 1, found
    messages = [m for m in bags.read_bag(found[0]) if m.topic == spec.bag_name]
    t0 = messages[0].timestamp_ns
    return [((m.timestamp_ns - t0) / NS, float(m.value.data)) for m in messages]


def _first_above(series: list[tuple[float, float]], level: float) -> float:
    return next(t for t, v in series if v > level)


def _recorded_twin(domain: int, tmp: Path, scenario: str) -> TwinProcess:
    """A twin in wall time that records its outputs (model-stamped) into ``tmp/runs``.

    max_lag 60 s: a loaded machine delays the model but never makes it skip; a skip (max_lag 0.5 s by
    default) would add its skipped time to the stamps between the hook-load and the bottom steps
    (a CI run measured L/C as 1.16 s)."""
    values = {"scenario": SCENARIOS / scenario, "dt": 0.001, "publish_rate": 1 / SAMPLE, "record": True,
              "record_dir": tmp / "runs", "max_lag": 60.0}
    return TwinProcess(domain, values, log=tmp / "twin.log")


def test_winch_velocity_yields_the_downhole_tension_wave(domain: int, tmp_path: Path) -> None:
    """Pick up at 300 ft/min against the stuck tool: hook load +ΔF at once, the bottom +2ΔF after L/C ≈ 1 s
    of model time (read from the output stamps the node recorded)."""
    with _recorded_twin(domain, tmp_path, "cable_pickup.yaml") as twin, RosPeer(domain) as peer:
        hook = peer.subscribe(topics.HOOKLOAD_PREDICTED)
        bottom = peer.subscribe(topics.DOWNHOLE_TENSION)
        peer.wait_for_subscribers([topics.WINCH_VELOCITY], STARTUP)
        peer.wait_until(lambda: len(bottom) > 5, STARTUP, "the first samples")
        hook0, bottom0 = hook[-1][1].data, bottom[-1][1].data

        def pick_up() -> None:
            peer.publisher(topics.WINCH_VELOCITY, best_effort=True).publish(_float(-PICKUP))

        peer.wait_until(lambda: bottom[-1][1].data > bottom0 + DELTA_F, 20.0, "the bottom tension step",
                        every=pick_up)
        stepped = len(bottom)  # then 1 s of model time more: at least 100 samples of 10 ms
        peer.wait_until(lambda: len(bottom) > stepped + 1.0 / SAMPLE, 20.0, "the plateau", every=pick_up)
        assert twin.stop() == 0, twin.output()
    hook_s = _bag_series(tmp_path / "runs", topics.HOOKLOAD_PREDICTED)
    bottom_s = _bag_series(tmp_path / "runs", topics.DOWNHOLE_TENSION)
    assert hook_s[0][1] == pytest.approx(hook0, abs=1.0) and bottom_s[0][1] == pytest.approx(bottom0, abs=1.0)
    t_hook = _first_above(hook_s, hook0 + 0.5 * DELTA_F)
    t_bottom = _first_above(bottom_s, bottom0 + DELTA_F)
    assert t_bottom - t_hook == pytest.approx(CABLE_LENGTH / CABLE_C, abs=1.5 * SAMPLE)  # the 10 ms sample grid
    plateau = [v - bottom0 for t, v in bottom_s if t_bottom + 0.2 < t < t_bottom + 0.8]
    hook_plateau = [v - hook0 for t, v in hook_s if t_hook + 0.2 < t < t_hook + 0.9]
    assert len(plateau) >= 55 and len(hook_plateau) >= 65
    assert statistics.median(plateau) == pytest.approx(2 * DELTA_F, rel=0.03)
    assert statistics.median(hook_plateau) == pytest.approx(DELTA_F, rel=0.03)


def test_bit_stick_via_top_drive_speed_yields_the_torque_step(domain: int, tmp_path: Path) -> None:
    """100 RPM at the top drive, the bit stuck: surface torque +ΔT at once, bit torque +2ΔT after L/C_s ≈ 1 s
    of model time."""
    od, id_ = 4 * si.INCH, 3.5 * si.INCH
    polar = math.pi * (od**4 - id_**4) / 32
    c_s = math.sqrt(STEEL.shear_modulus / STEEL.density)
    omega = 100 * 2 * math.pi / si.MINUTE
    delta_t = STEEL.density * polar * c_s * omega  # N·m, ≈ 1131 (834 ft·lbf)
    with _recorded_twin(domain, tmp_path, "topdrive_bit_stick.yaml") as twin, RosPeer(domain) as peer:
        surface = peer.subscribe(topics.TORQUE_PREDICTED)
        bit = peer.subscribe(topics.DOWNHOLE_TORQUE)
        peer.wait_for_subscribers([topics.TOP_DRIVE_SPEED], STARTUP)
        peer.wait_until(lambda: len(surface) > 5, STARTUP, "the first torque samples")

        def turn() -> None:
            peer.publish_float(topics.TOP_DRIVE_SPEED, omega)

        peer.wait_until(lambda: bit[-1][1].data > delta_t, 20.0, "the bit torque step", every=turn)
        stepped = len(bit)
        peer.wait_until(lambda: len(bit) > stepped + 0.8 / SAMPLE, 20.0, "the plateau", every=turn)
        assert twin.stop() == 0, twin.output()
    surface_s = _bag_series(tmp_path / "runs", topics.TORQUE_PREDICTED)
    bit_s = _bag_series(tmp_path / "runs", topics.DOWNHOLE_TORQUE)
    assert surface_s[0][1] == pytest.approx(0.0, abs=1.0) and bit_s[0][1] == pytest.approx(0.0, abs=1.0)
    t_surface = _first_above(surface_s, 0.5 * delta_t)
    t_bit = _first_above(bit_s, delta_t)
    assert t_bit - t_surface == pytest.approx(10460 * si.FOOT / c_s, abs=1.5 * SAMPLE)  # the 10 ms sample grid
    at_surface = [v for t, v in surface_s if t_surface + 0.2 < t < t_surface + 0.9]
    at_bit = [v for t, v in bit_s if t_bit + 0.2 < t < t_bit + 0.7]
    assert len(at_surface) >= 65 and len(at_bit) >= 45
    assert statistics.median(at_surface) == pytest.approx(delta_t, rel=0.03)
    assert statistics.median(at_bit) == pytest.approx(2 * delta_t, rel=0.03)
