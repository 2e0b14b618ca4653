"""The twin core (no ROS) under bad live input: plausibility, re-anchoring, implausible model states,
debounced stale alarms, parameter rules and bounded memory (docs/ros.md "Robustness").

Every test drives :class:`TwinCore` in bag time (``skip=False``), so nothing here depends on
wall-clock speed.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from athena_ros import limits
from athena_ros.errors import InputError
from athena_ros.model import si
from athena_ros.model.config import Scenario
from athena_ros.model.engine import Engine, Event, SurfaceCommand
from athena_ros.scenario import load_scenario
from athena_ros.twin import params
from athena_ros.twin.core import (
    ERROR,
    HELD_ALARMS,
    MAX_PENDING_INPUTS,
    MODEL_ERROR_HOLD,
    NS,
    OK,
    PERIOD_WINDOW,
    RECENT_EVENTS,
    WARN,
    YIELD_STRESS,
    AlarmEvent,
    InputKind,
    InputLimits,
    TwinCore,
    TwinSettings,
)

SCENARIOS = Path(__file__).parent / "data" / "bags" / "scenarios"
PICKUP_WELL = SCENARIOS / "cable_pickup.yaml"
TOPDRIVE_WELL = SCENARIOS / "topdrive_bit_stick.yaml"
T0 = 1_704_067_200 * NS
MS = NS // 1000

#: The 0.464 in cable of model.md §1/§7.
CABLE_AREA = math.pi / 4 * (0.464 * si.INCH) ** 2


def live(path: Path) -> Scenario:
    return load_scenario(path, live=True)


def core_for(path: Path = PICKUP_WELL, *, limits_: InputLimits | None = None, **settings: object) -> TwinCore:
    settings.setdefault("max_lag", 60.0)
    if limits_ is not None:
        settings["limits"] = limits_
    core = TwinCore(live(path), TwinSettings(dt=1e-3, **settings))  # type: ignore[arg-type]
    core.start(T0)
    return core


def at(seconds: float) -> int:
    return T0 + round(seconds * NS)


def feed(core: TwinCore, kind: InputKind, values: list[float], every_s: float, start_s: float = 0.0) -> list:
    """Receive ``values`` every ``every_s`` s from ``start_s`` on, advancing to each stamp first (as a replay)."""
    out = []
    for k, value in enumerate(values):
        stamp = at(start_s + k * every_s)
        core.advance_to(stamp, skip=False)
        out.append(core.receive(kind, value, stamp))
    return out


def status(core: TwinCore, kind: InputKind, seconds: float):  # type: ignore[no-untyped-def]
    return next(e for e in core.diagnostics(at(seconds)) if e.name == f"athena_twin: input {kind.value}")


def lines(alarms: list[AlarmEvent], code: str) -> list[str]:
    return [a.line for a in alarms if a.code == code]


# --------------------------------------------------------------------------- depth counter


def test_one_depth_counter_reading_of_19000_m_between_readings_of_100_m_is_rejected() -> None:
    """The issue's case: 100 m at 50 Hz, one reading of 19,000 m, then 100 m again.  The reading
    implies ≥ 189,000 m/s (18,900 m over at least 0.1 s) against 30 m/s: rejected, counted, alarmed,
    never fed; the counter stays at rest, so the hook load stays at its static value to the newton."""
    core = core_for()
    feed(core, InputKind.WINCH_POSITION, [100.0] * 25, 0.02)
    core.advance_to(at(0.5), skip=False)
    static = core.snapshot.hookload
    rejection = core.receive(InputKind.WINCH_POSITION, 19_000.0, at(0.5))
    assert rejection is not None
    assert "surface speed of at least 1.89e+05 m/s, beyond the limit 30 m/s" in rejection.reason
    assert status(core, InputKind.WINCH_POSITION, 0.5).level == WARN
    feed(core, InputKind.WINCH_POSITION, [100.0] * 100, 0.02, start_s=0.52)
    core.advance_to(at(2.6), skip=False)
    hook = [s.hookload for s in core.pop_samples()]
    assert max(abs(h - static) for h in hook) < 1.0  # N; the defect sent it to ~1e8
    assert core.command(at(2.6)).position == pytest.approx(0.0, abs=1e-12)
    counts = core.input_counts(InputKind.WINCH_POSITION)
    assert (counts["received"], counts["rejected"], counts["reanchors"]) == (125, 1, 0)
    after = status(core, InputKind.WINCH_POSITION, 2.6)
    assert after.level == OK and "1 rejected before" in after.message
    alarms = core.pop_alarms()
    assert lines(alarms, "INPUT REJECTED surface/winch/position")[0].startswith("ALARM INPUT REJECTED")
    assert lines(alarms, "INPUT REJECTED surface/winch/position")[-1].startswith("CLEARED")
    assert core.reinitialisations == 0


def test_without_the_speed_limit_the_jump_is_an_implausible_state_and_the_model_is_reinitialised() -> None:
    """With the speed test switched off (1e9 m/s) the 18,900 m jump reaches the engine in one step:
    tension ≈ EA·Δu/L ≈ 1e10 N, far beyond 3 × the cable's breaking load (π/4·d²·135 ksi ≈ 102 kN).
    The state is not published; MODEL IMPLAUSIBLE, an ERROR, and the engine re-initialised at rest."""
    core = core_for(limits_=InputLimits(velocity=1e9))
    feed(core, InputKind.WINCH_POSITION, [100.0] * 10, 0.02)
    core.advance_to(at(0.2), skip=False)
    core.pop_samples()
    assert core.receive(InputKind.WINCH_POSITION, 19_000.0, at(0.2)) is None
    core.advance_to(at(0.3), skip=False)
    assert core.reinitialisations == 1
    alarm = next(a for a in core.pop_alarms() if a.code == "MODEL IMPLAUSIBLE")
    assert "× the estimated breaking load" in alarm.text and "(limit 3 ×)" in alarm.text
    model = next(e for e in core.diagnostics(at(0.3)) if e.name == "athena_twin: model")
    assert model.level == ERROR and model.values["reinitialisations"] == "1"
    samples = core.pop_samples()
    assert max(abs(s.hookload) for s in samples) < 3 * YIELD_STRESS * CABLE_AREA
    # re-initialised from the current inputs: the counter's 19,000 m is the new rest position
    assert core.command(at(0.3)).position == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("speed", [25.0, 29.9])
def test_a_counter_moving_just_under_the_speed_limit_is_accepted(speed: float) -> None:
    core = core_for()
    results = feed(core, InputKind.WINCH_POSITION, [1000.0 - speed * 0.1 * k for k in range(20)], 0.1)
    assert results == [None] * 20


@pytest.mark.parametrize("speed", [30.1, 40.0])
def test_a_counter_moving_just_over_the_speed_limit_is_rejected(speed: float) -> None:
    core = core_for()
    results = feed(core, InputKind.WINCH_POSITION, [1000.0, 1000.0 - speed * 0.1], 0.1)
    assert results[0] is None and results[1] is not None and "surface speed" in results[1].reason


def test_a_burst_bunched_by_the_transport_is_not_a_jump() -> None:
    """Readings of a counter moving at 2 m/s, sent 20 ms apart (4 cm each) but received within a
    millisecond: each interval counts as at least 0.1 s, so 4 cm implies 0.4 m/s, not 40 m/s."""
    core = core_for()
    core.receive(InputKind.WINCH_POSITION, 500.0, at(0.0))
    for k in range(1, 20):
        assert core.receive(InputKind.WINCH_POSITION, 500.0 - 0.04 * k, at(0.5) + k * 50_000) is None


@pytest.mark.parametrize("readings", [3, 5])
def test_a_depth_counter_reset_re_anchors_after_n_consistent_readings(readings: int) -> None:
    """Pulling out at 0.5 m/s on the counter (1500 m, read at 20 Hz), the counter is reset to 0 and counts on.
    The first N−1 readings at the new level are rejected (the surface is held), the N-th re-anchors:
    the counter is re-referenced, the surface does not jump, and then follows the counter again."""
    core = core_for(limits_=InputLimits(reanchor_readings=readings))
    every = 0.05
    before = [1500.0 - 0.5 * every * k for k in range(20)]
    feed(core, InputKind.WINCH_POSITION, before, every)
    after = [0.0 - 0.5 * every * k for k in range(20)]
    results = feed(core, InputKind.WINCH_POSITION, after, every, start_s=20 * every)
    assert [r is not None for r in results[:readings]] == [True] * (readings - 1) + [False]
    assert all(r is None for r in results[readings:])
    core.advance_to(at(2.0), skip=False)
    counts = core.input_counts(InputKind.WINCH_POSITION)
    assert (counts["rejected"], counts["reanchors"]) == (readings - 1, 1)
    # the commanded surface moved 0.5 m/s × 19 intervals before the reset, was held for N−1 readings,
    # then moved with the counter for the remaining 20 − N intervals: never a jump
    held = 0.5 * every * 19
    expected = -(held + 0.5 * every * (20 - readings))
    assert core.command(at(2.0)).position == pytest.approx(expected, abs=1e-9)
    samples = core.pop_samples()
    surface = np.array([s.hookload for s in samples])
    assert np.all(np.isfinite(surface)) and core.reinitialisations == 0
    assert any(a.code == "INPUT RE-ANCHORED surface/winch/position" and a.raised for a in core.pop_alarms())


def test_a_glitch_inside_a_reset_streak_restarts_the_streak() -> None:
    """Consistency is among the rejected readings: 0, 0, NaN, 0, 0 is two streaks of two, no re-anchor (N = 3)."""
    core = core_for(limits_=InputLimits(reanchor_readings=3))
    results = feed(core, InputKind.WINCH_POSITION, [1500.0, 0.0, 0.0, math.nan, 0.0, 0.0], 0.05)
    assert [r is None for r in results] == [True, False, False, False, False, False]
    assert core.input_counts(InputKind.WINCH_POSITION)["reanchors"] == 0


# --------------------------------------------------------------------------- winch velocity, top drive


@pytest.mark.parametrize(("step", "accepted"), [(-2.5, True), (-2.9, True), (-3.0, False), (-20.0, False)])
def test_winch_velocity_jumps_beyond_3_g_are_rejected(step: float, accepted: bool) -> None:
    """From rest, a change of ΔV within one 20 ms message implies at least ΔV / 0.1 s; 3 g is 29.42 m/s²,
    so a step of 2.9 m/s passes and one of 3.0 m/s does not.  A rejected step holds the last good velocity."""
    core = core_for()
    feed(core, InputKind.WINCH_VELOCITY, [0.0] * 5, 0.02)
    result = core.receive(InputKind.WINCH_VELOCITY, step, at(0.1))
    assert (result is None) is accepted
    core.advance_to(at(0.12), skip=False)
    assert core.command(at(0.12)).velocity == (step if accepted else 0.0)
    if not accepted:
        assert result is not None and "surface acceleration" in result.reason
        assert f"beyond the limit {limits.MAX_SURFACE_ACCELERATION:g} m/s²" in result.reason
        # the next plausible reading is taken as usual
        assert core.receive(InputKind.WINCH_VELOCITY, -0.5, at(0.12)) is None
        core.advance_to(at(0.14), skip=False)
        assert core.command(at(0.14)).velocity == -0.5


def test_a_sustained_velocity_step_beyond_the_limit_re_anchors() -> None:
    """A genuine fast change the limits call implausible is not locked out: N consistent readings take it."""
    core = core_for()
    feed(core, InputKind.WINCH_VELOCITY, [0.0] * 5, 0.02)
    results = feed(core, InputKind.WINCH_VELOCITY, [-6.0] * 6, 0.02, start_s=0.1)
    assert [r is None for r in results] == [False, False, False, False, True, True]
    core.advance_to(at(0.3), skip=False)
    assert core.command(at(0.3)).velocity == -6.0


@pytest.mark.parametrize(("speed", "accepted"), [(30.0, True), (35.0, True), (36.0, False), (60.0, False)])
def test_top_drive_speed_jumps_beyond_300_rad_per_s2_are_rejected(speed: float, accepted: bool) -> None:
    """5 rad/s, then a jump: 30 rad/s more within one message is ≥ 300 rad/s², the limit."""
    core = core_for(TOPDRIVE_WELL)
    feed(core, InputKind.TOP_DRIVE_SPEED, [5.0] * 5, 0.02)
    result = core.receive(InputKind.TOP_DRIVE_SPEED, speed, at(0.1))
    assert (result is None) is accepted
    core.advance_to(at(0.12), skip=False)
    assert core.command(at(0.12)).rotary_speed == (speed if accepted else 5.0)


def test_the_first_reading_of_a_topic_has_nothing_to_jump_from() -> None:
    """The twin may start during a move: a first velocity of 3 m/s (a jump from rest by the 3 g rule) is taken."""
    core = core_for()
    assert core.receive(InputKind.WINCH_VELOCITY, 3.0, at(0.0)) is None


def test_the_top_drive_magnitude_limit_is_the_shared_physical_bound() -> None:
    core = core_for(TOPDRIVE_WELL)
    assert core.receive(InputKind.TOP_DRIVE_SPEED, 0.99 * limits.MAX_ROTARY_SPEED, at(0.0)) is None
    rejection = core.receive(InputKind.TOP_DRIVE_SPEED, 1.01 * limits.MAX_ROTARY_SPEED, at(0.5))
    assert rejection is not None and "beyond the believable limit" in rejection.reason


# --------------------------------------------------------------------------- implausible model states


class _GoesNonFinite(Engine):
    """The real engine whose tension turns NaN after its 100th step (once per instance family)."""

    poisoned = 0

    def step(self, dt: float, command: SurfaceCommand) -> None:
        super().step(dt, command)
        if _GoesNonFinite.poisoned == 0 and self.time >= 0.0995:
            _GoesNonFinite.poisoned += 1
            tension = self.state.tension.copy()
            tension[3] = math.nan
            self.state = replace(self.state, tension=tension)


def test_a_non_finite_state_is_never_published_and_reinitialises_the_engine() -> None:
    _GoesNonFinite.poisoned = 0
    core = TwinCore(live(PICKUP_WELL), TwinSettings(dt=1e-3, publish_interval=1e-3), engine_factory=_GoesNonFinite)
    core.start(T0)
    first = core.engine
    core.advance_to(at(0.3), skip=False)
    assert core.engine is not first and core.reinitialisations == 1 and core.divergences == 0
    samples = core.pop_samples()
    assert len(samples) == 301
    assert all(np.all(np.isfinite(s.tension)) for s in samples)
    alarm = next(a for a in core.pop_alarms() if a.code == "MODEL IMPLAUSIBLE")
    assert alarm.raised and "non-finite tension" in alarm.text and "re-initialised" in alarm.text
    assert next(e for e in core.diagnostics(at(0.3)) if e.name == "athena_twin: model").level == ERROR
    # ERROR for MODEL_ERROR_HOLD s of model time, WARN after (it did happen)
    for seconds, level in ((0.05 + MODEL_ERROR_HOLD, ERROR), (0.15 + MODEL_ERROR_HOLD, WARN)):
        core.advance_to(at(seconds), skip=False)
        assert next(e for e in core.diagnostics(at(seconds)) if e.name == "athena_twin: model").level == level


def test_breaking_load_is_the_steel_area_times_135_ksi() -> None:
    """Cable: π/4·(0.464 in)²·135 ksi = 101.6 kN; the bit-stick pipe 4 in × 3.5 in: π/4·(OD²−ID²)·135 ksi."""
    cable = core_for().breaking_load
    assert np.allclose(cable, CABLE_AREA * 135e3 * si.PSI, rtol=1e-12)
    assert cable[0] == pytest.approx(101.6e3, rel=1e-3)
    pipe = core_for(TOPDRIVE_WELL).breaking_load
    area = math.pi / 4 * ((4 * si.INCH) ** 2 - (3.5 * si.INCH) ** 2)
    assert np.allclose(pipe, area * YIELD_STRESS, rtol=1e-12)


def test_the_pickup_wave_stays_far_inside_the_plausible_loads() -> None:
    """The reference pickup (model.md §7 case 1) reaches ~24 kN: a quarter of the cable's estimated breaking load."""
    core = core_for()
    feed(core, InputKind.WINCH_VELOCITY, [-300 * si.FOOT / si.MINUTE] * 26, 0.1)
    assert core.reinitialisations == 0
    assert 0.2 < core.load_ratio < 0.3


# --------------------------------------------------------------------------- stale alarm debounce


def test_input_timeout_below_the_input_period_does_not_flap_and_is_diagnosed() -> None:
    """Messages every 0.1 s with input_timeout 0.05 s: the input is stale half of the time.  One ALARM
    line (not one per message), no CLEARED, an ERROR on the input and INPUT TIMEOUT.  Raising
    input_timeout to 0.5 s clears INPUT TIMEOUT, and the stale alarm once the input has stayed fresh 1 s."""
    core = core_for(input_timeout=0.05)
    alarms: list[AlarmEvent] = []
    for k in range(40):
        core.advance_to(at(0.1 * k), skip=False)
        core.receive(InputKind.WINCH_VELOCITY, 0.0, at(0.1 * k))
        core.advance_to(at(0.1 * k + 0.07), skip=False)  # a tick while it is stale
        alarms += core.pop_alarms()
    stale = lines(alarms, "STALE INPUT surface/winch/velocity")
    assert len(stale) == 1 and stale[0].startswith("ALARM STALE INPUT surface/winch/velocity: WARN")
    assert lines(alarms, "INPUT TIMEOUT surface/winch/velocity")[0].startswith("ALARM INPUT TIMEOUT")
    diag = status(core, InputKind.WINCH_VELOCITY, 3.97)
    assert diag.level == ERROR and "below its period 0.1 s" in diag.message
    assert float(diag.values["period_s"]) == pytest.approx(0.1, abs=1e-6)
    core.settings = replace(core.settings, input_timeout=0.5)
    for k in range(40, 70):
        core.advance_to(at(0.1 * k), skip=False)
        core.receive(InputKind.WINCH_VELOCITY, 0.0, at(0.1 * k))
        alarms += core.pop_alarms()
    cleared = [a for a in alarms if not a.raised]
    assert [a.code for a in cleared] == ["INPUT TIMEOUT surface/winch/velocity", "STALE INPUT surface/winch/velocity"]
    # the stale alarm clears a full alarm_clear_hold after the message from which on the input stayed
    # fresh (t = 3.9 s: under the new timeout it never went stale after it)
    assert at(4.9) <= cleared[1].stamp_ns <= at(5.0)
    assert status(core, InputKind.WINCH_VELOCITY, 6.9).level == OK


def test_a_short_dropout_clears_only_after_the_input_stayed_fresh() -> None:
    """20 Hz input, input_timeout 0.2 s, one 0.3 s gap: ALARM at 0.2 s into the gap; the alarm clears
    1 s (alarm_clear_hold) after the input resumed, not at its first message."""
    core = core_for(input_timeout=0.2)
    stamps = [0.05 * k for k in range(20)] + [0.95 + 0.3 + 0.05 * k for k in range(40)]
    alarms: list[AlarmEvent] = []
    for t in stamps:
        core.advance_to(at(t), skip=False)
        core.receive(InputKind.WINCH_VELOCITY, 0.0, at(t))
        alarms += core.pop_alarms()
    events = [a for a in alarms if a.code == "STALE INPUT surface/winch/velocity"]
    assert [a.raised for a in events] == [True, False]
    assert events[1].stamp_ns >= at(1.25 + 1.0)
    assert events[1].stamp_ns <= at(1.25 + 1.0 + 0.05)


def test_held_alarms_never_expire_on_the_hold_time() -> None:
    core = core_for()
    core.set_condition("NO CLOCK", True, "no /clock")
    core.advance_to(at(5.0), skip=False)
    assert "NO CLOCK" in core.active_alarms and "NO CLOCK".startswith(HELD_ALARMS)
    core.set_condition("NO CLOCK", False)
    assert [(a.code, a.raised) for a in core.pop_alarms()] == [("NO CLOCK", True), ("NO CLOCK", False)]


# --------------------------------------------------------------------------- real time at start-up


def test_measuring_the_step_cost_leaves_the_engine_untouched() -> None:
    core = core_for()
    state = core.engine.state
    cost = core.measure_step_cost(5)
    assert cost > 0 and core.engine.state is state and core.engine.time == 0.0
    assert core.diagnostics(at(0.0))[0].values["startup_step_cost_us"] == f"{cost * 1e6:.3f}"


def test_a_step_that_costs_more_than_dt_raises_real_time_and_warns_the_timing_status() -> None:
    core = TwinCore(live(PICKUP_WELL), TwinSettings(dt=1e-3))
    assert core.check_real_time(2e-3) is False  # before start: the node checks at once
    assert core.check_real_time(2e-3) is False  # raised once
    core.start(T0)
    raised = core.pop_alarms()
    assert [(a.code, a.raised, a.stamp_ns) for a in raised] == [("REAL TIME", True, T0)]
    assert "raise dt or coarsen the mesh" in raised[0].text
    timing = core.diagnostics(T0)[0]
    assert timing.level == WARN and "REAL TIME" in timing.message
    assert core.check_real_time(0.5e-3) is True
    assert [(a.code, a.raised) for a in core.pop_alarms()] == [("REAL TIME", False)]


def test_a_window_that_skipped_most_of_its_clock_is_an_error() -> None:
    core = core_for()
    timing = core.diagnostics(at(1.0), {"window_clock_s": 1.0, "window_skipped_s": 0.9})[0]
    assert timing.level == ERROR and "cannot keep up" in timing.message
    assert core.diagnostics(at(1.0), {"window_clock_s": 1.0, "window_skipped_s": 0.1})[0].level == OK


# --------------------------------------------------------------------------- parameters


def _values(**changes: object) -> dict[str, params.ParamValue]:
    values: dict[str, params.ParamValue] = {spec.name: spec.default for spec in params.PARAMS}
    values.update(changes)  # type: ignore[arg-type]
    return values


def test_max_lag_below_a_few_ticks_is_refused() -> None:
    """The lag after a tick is about one tick period; a max_lag below it would skip every step.
    At 250 Hz and dt 1 ms the least max_lag is 5 × 4 ms + 2 ms = 22 ms."""
    scenario = live(PICKUP_WELL)
    with pytest.raises(InputError, match=r"max_lag = 0.021 s is below 5 tick periods \+ 2 dt = 0.022 s"):
        params.settings_from(_values(max_lag=0.021, dt=0.001, tick_rate=250.0), scenario)
    assert params.settings_from(_values(max_lag=0.022, dt=0.001, tick_rate=250.0), scenario).max_lag == 0.022
    with pytest.raises(InputError, match="max_lag = 0.5 s is below"):
        params.settings_from(_values(max_lag=0.5, tick_rate=1.0, dt=0.001), scenario)
    with pytest.raises(InputError, match="max_lag must be at least 2 dt"):
        TwinSettings(dt=1e-3, max_lag=1e-3)


def test_plausibility_parameters_reach_the_limits() -> None:
    settings = params.settings_from(
        _values(max_surface_speed=10.0, max_surface_acceleration=5.0, max_rotary_speed=20.0,
                max_rotary_acceleration=50.0, reanchor_readings=7, breaking_load_factor=4.0),
        live(PICKUP_WELL),
    )
    assert settings.limits == InputLimits(velocity=10.0, acceleration=5.0, rotary_speed=20.0,
                                          rotary_acceleration=50.0, reanchor_readings=7)
    assert settings.breaking_load_factor == 4.0
    defaults = params.settings_from(_values(), live(PICKUP_WELL)).limits
    assert (defaults.velocity, defaults.acceleration) == (limits.MAX_SURFACE_SPEED, limits.MAX_SURFACE_ACCELERATION)
    assert params.BY_NAME["reanchor_readings"].check(1) is not None
    assert params.BY_NAME["reanchor_readings"].check(2.5) is not None


def test_unknown_parameter_names_are_refused_with_a_suggestion(tmp_path: Path) -> None:
    path = tmp_path / "twin.yaml"
    path.write_text("athena_twin:\n  ros__parameters:\n    publish_rte: 50.0\n    use_sim_time: true\n")
    with pytest.raises(InputError, match=r"unknown parameter 'publish_rte' \(did you mean 'publish_rate'\?\)"):
        params.load_params_file(path)
    assert params.unknown_names(["use_sim_time", "qos_overrides./alarms.publisher.depth", "max_lag"]) == []


@pytest.mark.parametrize(
    ("body", "why"),
    [
        (None, "no such file"),
        ("athena_twin:\n  ros__parameters:\n    dt: [\n", "line 4: not valid YAML"),
        ("- just\n- a list\n", "expected 'node_name: ros__parameters"),
        (b"\xff\xfe\x00junk", "not UTF-8"),
    ],
)
def test_a_bad_params_file_is_one_input_error(tmp_path: Path, body: str | bytes | None, why: str) -> None:
    path = tmp_path / "twin.yaml"
    if isinstance(body, bytes):
        path.write_bytes(body)
    elif body is not None:
        path.write_text(body)
    with pytest.raises(InputError, match=why) as info:
        params.check_params_file(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


# --------------------------------------------------------------------------- memory


class _EventEveryStep(Engine):
    """The real engine, logging one event per step (as a chattering jar would)."""

    def step(self, dt: float, command: SurfaceCommand) -> None:
        super().step(dt, command)
        self.events.append(Event(time=self.time, kind="jar_firing", detail="test"))


def test_nothing_in_the_core_grows_without_bound() -> None:
    """5,000 steps with an engine event each, samples and alarms never collected, 3,000 inputs while the
    model stands still, a rejected value every 10 ms: every buffer stays at its bound."""
    settings = TwinSettings(dt=1e-3, publish_interval=1e-3, max_pending=64, max_lag=60.0)
    settings = replace(settings, limits=InputLimits(reanchor_readings=2))
    core = TwinCore(live(PICKUP_WELL), settings, engine_factory=_EventEveryStep)
    for k in range(3000):  # before start: the model does not advance (no /clock yet)
        core.receive(InputKind.WINCH_VELOCITY, -0.001 * (k % 7), None)
    assert core.pending_counts["pending_inputs"] <= MAX_PENDING_INPUTS
    core.start(T0)
    for k in range(500):
        # 0, 0, -10, -10, 0, 0, ...: every second reading is a jump and the next re-anchors (an alarm line each)
        core.receive(InputKind.WINCH_VELOCITY, -10.0 * ((k // 2) % 2), at(0.01 * k))
        core.receive(InputKind.HOOKLOAD, 1e4, at(0.01 * k))
        core.advance_to(at(0.01 * (k + 1)), skip=False)
    counts = core.pending_counts
    assert core.steps == 5000 and core.engine_events == 5000
    assert counts["engine_events"] == 0 and counts["recent_events"] == RECENT_EVENTS
    assert counts["samples"] == 64 and core.dropped_samples == 5001 - 64
    assert counts["alarm_lines"] <= 64 and core.dropped_alarms > 0
    assert counts["period_intervals"] == PERIOD_WINDOW and counts["active_alarms"] <= 4
    assert core.input_counts(InputKind.WINCH_VELOCITY)["reanchors"] == 249


def test_inputs_piling_up_before_start_are_coalesced_to_the_latest() -> None:
    core = TwinCore(live(PICKUP_WELL), TwinSettings(dt=1e-3))
    for k in range(3000):
        core.receive(InputKind.WINCH_VELOCITY, -0.001 * (k % 7), None)
    assert core.pending_counts["pending_inputs"] <= MAX_PENDING_INPUTS and core.coalesced_inputs > 0
    core.start(T0)
    core.advance_to(at(0.01), skip=False)
    assert core.command(at(0.01)).velocity == -0.001 * (2999 % 7)


def test_coalescing_keeps_a_depth_counter_re_anchor() -> None:
    """A reset inside inputs that pile up while the model stands still: after coalescing, the kept
    reading re-anchors, so the surface stays where it was."""
    core = core_for(limits_=InputLimits(reanchor_readings=2))
    core.receive(InputKind.WINCH_POSITION, 1500.0, at(0.0))
    core.advance_to(at(0.01), skip=False)
    core.receive(InputKind.WINCH_POSITION, 0.0, at(0.01))
    core.receive(InputKind.WINCH_POSITION, 0.0, at(0.01))  # re-anchors
    for _ in range(MAX_PENDING_INPUTS + 10):
        core.receive(InputKind.TOP_DRIVE_SPEED, 0.0, at(0.01))
    assert core.coalesced_inputs > 0
    core.advance_to(at(0.05), skip=False)
    assert core.command(at(0.05)).position == pytest.approx(0.0, abs=1e-12)


def test_the_memory_bench_loop_keeps_every_buffer_at_a_few_entries() -> None:
    """A short run of bench/bench_memory.py (12 s of model time of the jarring well, config/bags/jarring_stuck_fish.yaml, the jar firing, an
    implausible reading every 2 s (6 in all), collected every 4 ms as the node does): lengths only, no RSS."""
    import importlib.util

    path = Path(__file__).parents[1] / "bench" / "bench_memory.py"
    spec = importlib.util.spec_from_file_location("bench_memory", path)
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    result = bench.run(0.2, glitch_seconds=2.0, echo=False)
    assert result["steps"] == 12_000 and result["samples"] == 601
    assert result["rejected"] == 6 and result["engine_events"] >= 2
    longest = result["longest_buffers"]
    assert longest["samples"] <= 1 and longest["alarm_lines"] <= 3 and longest["pending_inputs"] <= 2
    assert longest["engine_events"] == 0 and longest["recent_events"] == result["engine_events"]
    assert longest["period_intervals"] == PERIOD_WINDOW and longest["active_alarms"] <= 2
