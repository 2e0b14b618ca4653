"""The live twin and the string in the hole (issue 10): ``downhole/md``, depth-counter and velocity
driving the tool's depth, the APPROACHING TD / TOOL NEAR SURFACE alarms and their distances, the
node caches following the engine's topology (twin core level; athena_ros/twin/depth.py)."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from conftest import FOOT, INCH, LBF, cable, make_scenario, tube

from athena_ros import bag as bags
from athena_ros import depth
from athena_ros.errors import InputError
from athena_ros.model.config import SectionKind
from athena_ros.twin import params, topics
from athena_ros.twin.core import NS, InputKind, TwinCore, TwinSettings
from athena_ros.twin.depth import APPROACHING_TD, NEAR_SURFACE, PULLED_OUT, DepthAlarmSettings
from athena_ros.twin.messages import sample_messages

T0 = 1_000 * NS
CABLE_LENGTH = 300.0  # m: a short cable, so the wave reaches the tool in 0.1 s
TOOL_LENGTH = 10.0 * FOOT


def _scenario(td: float):  # type: ignore[no-untyped-def]
    string = (cable(CABLE_LENGTH, name="cable"),
              tube(SectionKind.TOOL, TOOL_LENGTH, 3.5 * INCH, 1.5 * INCH, weight=300.0 * LBF, name="tool"))
    return make_scenario(string, depth=td, element_length=50.0 * FOOT, duration=1.0)


def _core(td: float, **settings: object) -> TwinCore:
    settings.setdefault("max_lag", 60.0)
    core = TwinCore(_scenario(td), TwinSettings(dt=1e-3, publish_interval=0.02, **settings))  # type: ignore[arg-type]
    core.start(T0)
    return core


def _drive(core: TwinCore, kind: InputKind, values: list[float], every_s: float = 0.1) -> None:
    """Feed ``values`` on ``kind`` every ``every_s`` s from the model's time now, advancing to each stamp."""
    start = core.model_stamp_ns
    for k, value in enumerate(values):
        stamp = start + round(k * every_s * NS)
        core.advance_to(stamp, skip=False)
        core.receive(kind, value, stamp)
    core.advance_to(start + round(len(values) * every_s * NS), skip=False)


def _codes(core: TwinCore) -> dict[str, bool]:
    """The last raised (True) / cleared (False) state of every alarm code seen."""
    out: dict[str, bool] = {}
    for event in core.pop_alarms():
        out[event.code] = event.raised
    return out


def test_downhole_md_is_the_tool_depth_and_follows_the_winch_velocity() -> None:
    """Running in at 1 m/s for 2 s, then held 0.5 s (the wave takes 0.09 s down the cable): ``downhole/md``
    (the sample's tool MD, the bottom node's current MD) is 2 m deeper within the stop's undamped wave
    (± v·L/C ≈ 0.09 m, doubled at the free end); the message carries the same number."""
    core = _core(td=1000.0)
    first = core.pop_samples()[0]
    assert first.tool_md == pytest.approx(float(first.node_md[-1]))
    assert first.tool_md == pytest.approx(CABLE_LENGTH + TOOL_LENGTH, abs=1e-9)  # t = 0: the rest MD
    _drive(core, InputKind.WINCH_VELOCITY, [1.0] * 20 + [0.0] * 5)
    last = core.pop_samples()[-1]
    assert last.tool_md - first.tool_md == pytest.approx(2.0, abs=0.2)
    messages = dict((spec.name, msg) for spec, msg in sample_messages(last))
    assert messages[topics.DOWNHOLE_MD.name].data == last.tool_md
    assert last.length_in_hole == pytest.approx(depth.length_in_hole(core.engine))


def test_depth_counter_drives_the_tool_depth() -> None:
    """``surface/winch/position`` readings from 0 to 1.9 m (a depth counter read at 10 Hz, 1 m/s): the
    tool goes 1.9 m deeper, as the same motion given as a velocity takes it (both within their waves:
    the counter moves the surface in 0.1 m steps)."""
    by_counter = _core(td=1000.0)
    start = by_counter.pop_samples()[0].tool_md
    _drive(by_counter, InputKind.WINCH_POSITION, [0.1 * k for k in range(20)])
    by_velocity = _core(td=1000.0)
    _drive(by_velocity, InputKind.WINCH_VELOCITY, [1.0] * 19 + [0.0])
    counter_md = by_counter.pop_samples()[-1].tool_md
    velocity_md = by_velocity.pop_samples()[-1].tool_md
    assert counter_md - start == pytest.approx(1.9, abs=0.2)
    assert counter_md == pytest.approx(velocity_md, abs=0.1)


def test_approaching_td_alarm_at_its_distance_while_running_in() -> None:
    """TD 20 m below the hanging tool.  Parked there: no alarm (it approaches nothing).  Running in at
    4 m/s: APPROACHING TD at once with the default 30 m; with 10 m only once the tool has run in 12 m
    (8 m above TD); cleared ``alarm_clear_hold`` after the winch stopped, and not raised by pulling
    back up."""
    hanging = _core(td=1000.0).pop_samples()[0].tool_md
    td = hanging + 20.0
    default = _core(td)
    _drive(default, InputKind.WINCH_VELOCITY, [0.0] * 5)
    assert APPROACHING_TD not in _codes(default)
    _drive(default, InputKind.WINCH_VELOCITY, [4.0] * 2)
    assert _codes(default).get(APPROACHING_TD) is True
    assert "m above TD" in default.active_alarms[APPROACHING_TD]
    near = _core(td, depth_alarms=DepthAlarmSettings(td_distance=10.0))
    _drive(near, InputKind.WINCH_VELOCITY, [4.0] * 25)  # 10 m in: 10 m above TD, within the waves
    assert APPROACHING_TD not in _codes(near)
    _drive(near, InputKind.WINCH_VELOCITY, [4.0] * 5)  # 12 m in: 8 m above TD
    assert _codes(near).get(APPROACHING_TD) is True
    assert "td_alarm_distance 10 m" in near.active_alarms[APPROACHING_TD]
    _drive(near, InputKind.WINCH_VELOCITY, [0.0] * 20 + [-4.0] * 5)  # stopped 2 s, then pulled up 2 m
    assert _codes(near).get(APPROACHING_TD) is False
    assert APPROACHING_TD not in near.active_alarms


def test_tool_near_surface_alarm_while_pulling_out_and_its_distance_parameter() -> None:
    """A 100 m string (tool at ~100 m MD) pulled out 2 m: no TOOL NEAR SURFACE with the default 60 m,
    raised with surface_alarm_distance 150 m (but not while running in); 0 switches it off."""
    short = (cable(90.0, name="cable"), tube(SectionKind.TOOL, TOOL_LENGTH, 3.5 * INCH, 1.5 * INCH,
                                              weight=300.0 * LBF, name="tool"))
    scenario = make_scenario(short, depth=1000.0, element_length=10.0, duration=1.0)
    for distance, speed, raised in ((60.0, -1.0, False), (150.0, -1.0, True), (150.0, 1.0, False),
                                    (0.0, -1.0, False)):
        core = TwinCore(scenario, TwinSettings(dt=1e-3, max_lag=60.0,
                                               depth_alarms=DepthAlarmSettings(surface_distance=distance)))
        core.start(T0)
        _drive(core, InputKind.WINCH_VELOCITY, [speed] * 20)
        assert (_codes(core).get(NEAR_SURFACE) is True) is raised, (distance, speed)
        if raised:
            assert f"surface_alarm_distance {distance:g} m" in core.active_alarms[NEAR_SURFACE]


def test_alarm_distances_are_parameters_with_defaults_in_metres() -> None:
    """``td_alarm_distance`` 30 m and ``surface_alarm_distance`` 60 m by default, changeable at run
    time, 0 = off, negative refused; they reach TwinSettings."""
    td, surface = params.BY_NAME["td_alarm_distance"], params.BY_NAME["surface_alarm_distance"]
    assert (td.default, td.unit, td.read_only) == (30.0, "m", False)
    assert (surface.default, surface.unit, surface.read_only) == (60.0, "m", False)
    assert td.check(-1.0) is not None and td.check(0.0) is None
    settings = params.settings_from({"td_alarm_distance": 12.5, "surface_alarm_distance": 0.0}, _scenario(1000.0))
    assert settings.depth_alarms == DepthAlarmSettings(td_distance=12.5, surface_distance=0.0)
    with pytest.raises(InputError, match="td_alarm_distance"):
        DepthAlarmSettings(td_distance=math.nan)


def test_node_caches_follow_the_engine_after_a_run_in() -> None:
    """After running in 30 m (payout: nodes enter at the surface), the core's node MDs, breaking loads,
    element midpoints and section ranges are those of the engine's nodes now; the bottom section's
    range ends at the last node and the downhole node is still the tool's top."""
    core = _core(td=1000.0)
    tool_top = core.downhole_node
    from_bottom = depth.node_count(core.engine) - 1 - tool_top
    _drive(core, InputKind.WINCH_VELOCITY, [3.0] * 100)
    engine = core.engine
    n = depth.node_count(engine)
    assert core.node_md.size == n and core.breaking_load.size == n - 1
    assert core.topology_version == depth.topology_version(engine)
    assert core._sections[-1][1] == n - 1
    assert core.downhole_node == n - 1 - from_bottom
    last = core.pop_samples()[-1]
    assert last.node_md is not None and last.node_md.size == last.tension.size == n


def test_replay_writes_string_md_for_each_topology(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``athena replay`` of a run-in: string/md once at the start and once per topology change after it,
    each as long as the string/tension profiles that follow it."""
    from athena_ros.replay import replay_bag

    scenario = replace(_scenario(1000.0), source=None)
    bag_in = tmp_path / "in"
    with bags.BagWriter(bag_in, flush_interval=math.inf) as writer:
        writer.add_topics([topics.WINCH_VELOCITY])
        for k in range(101):
            writer.write(topics.WINCH_VELOCITY.bag_name, T0 + k * NS // 10, bags.float64(3.0))
    out = tmp_path / "out"
    result = replay_bag(bag_in, scenario, TwinSettings(dt=1e-3, publish_interval=0.02), output_bag=out)
    messages = bags.read_bag(out)
    md_messages = [m for m in messages if m.topic == topics.STRING_MD.bag_name]
    versions = {s.topology_version for s in result.samples}
    assert len(md_messages) == len(versions)
    current = None
    for m in messages:
        if m.topic == topics.STRING_MD.bag_name:
            current = len(m.value.data)
        elif m.topic == topics.STRING_TENSION.bag_name:
            assert len(m.value.data) == current
    tool = [m.value.data for m in messages if m.topic == topics.DOWNHOLE_MD.bag_name]
    assert tool[-1] - tool[0] == pytest.approx(30.0, abs=0.2)


def test_pulling_out_past_the_top_section_holds_the_surface_with_an_alarm() -> None:
    """A 30 m cable and tool pulled out at 5 m/s for 10 s (50 m, past the 30 m of cable in the hole):
    offline that ends the run (PulledOutError); live the core raises PULLED OUT, holds the surface
    and goes on: model time reaches the clock, the tool stays in the hole (MD > 0) within the
    top section's length of where it began, and running back in moves it down again."""
    short = (cable(30.0, name="cable"), tube(SectionKind.TOOL, TOOL_LENGTH, 3.5 * INCH, 1.5 * INCH,
                                              weight=300.0 * LBF, name="tool"))
    scenario = make_scenario(short, depth=1000.0, element_length=3.0, duration=1.0)
    core = TwinCore(scenario, TwinSettings(dt=1e-3, max_lag=60.0))
    core.start(T0)
    start = core.pop_samples()[0].tool_md
    _drive(core, InputKind.WINCH_VELOCITY, [-5.0] * 100)
    assert core.model_stamp_ns == T0 + 10 * NS
    assert _codes(core).get(PULLED_OUT) is True
    assert "pulled out" in core.active_alarms[PULLED_OUT]
    held = core.pop_samples()[-1].tool_md
    assert 0.0 < held < start and start - held <= 30.0 + 0.5
    _drive(core, InputKind.WINCH_VELOCITY, [2.0] * 20)
    assert core.pop_samples()[-1].tool_md > held + 3.0
