"""The vacuum watch on a clock and an I/O the test controls: what it caps, when it stops, what it names."""

from __future__ import annotations

import pytest

import schemas
from schemas import keys
from services.common.bus import QueryTimeout
from services.common.config import ProcessConfig
from services.process.vacuum import VacuumRule, VacuumWatch

INPUTS = ["Vac_P1", "Vac_P2", "Vac_P3"]
PC = ProcessConfig()  # slow below 40 kPa, trip below 30, unreadable for 1 s


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


class Pub:
    def __init__(self, sent: list[tuple[str, object]], key: str) -> None:
        self.sent, self.key = sent, key

    def put(self, msg: object) -> None:
        self.sent.append((self.key, msg))


class Io:
    """The gateway's I/O query: each pressure input reads what ``kpa`` says, or the query fails."""

    def __init__(self) -> None:
        self.kpa = [60.0, 60.0, 60.0]
        self.down: str = ""  # 'bus': no answer; 'rws': the gateway answers that the controller is unreachable
        self.sent: list[tuple[str, object]] = []

    def publisher(self, key: str, **_kw: object) -> Pub:
        return Pub(self.sent, key)

    def query(self, key: str, req: schemas.IoRequest, reply_type: type, timeout: float) -> schemas.IoReply:
        assert key == keys.io_query("t") and req.op == "read" and timeout <= 0.5
        if self.down == "bus":
            raise QueryTimeout(f"{key}: no reply within {timeout} s")
        if self.down == "rws":
            return schemas.IoReply(ok=False, signal=req.signal, reason="read: cannot reach the controller")
        return schemas.IoReply(ok=True, signal=req.signal, value=self.kpa[INPUTS.index(req.signal)])

    def caps(self) -> list[float]:
        return [m.scale for k, m in self.sent if k == keys.motion_limit("t", "vacuum")]

    def stops(self) -> list[schemas.ProtectiveStop]:
        return [m for k, m in self.sent if k == keys.protective_stop("t", "vacuum")]


@pytest.fixture
def rig():
    io, clock = Io(), Clock()
    carried: list = [("transport", "transport")]
    watch = VacuumWatch(io, "t", PC, INPUTS, lambda: carried[0], clock=clock)
    return io, clock, carried, watch


def test_rule_slows_below_the_first_threshold_and_trips_below_the_second_naming_the_pair() -> None:
    rule = VacuumRule(PC, INPUTS)
    assert rule.judge([60.0, 58.0, 61.0], 0.0).level == "ok"
    v = rule.judge([60.0, 39.0, 61.0], 0.1)
    assert (v.level, v.pair) == ("slow", 1) and "cup pair 2 (Vac_P2)" in v.reason and "39.0 kPa" in v.reason
    v = rule.judge([29.5, 39.0, 61.0], 0.2)
    assert (v.level, v.pair) == ("trip", 0) and "vacuum lost on cup pair 1 (Vac_P1): 29.5 kPa" in v.reason


def test_rule_lifts_the_cap_only_a_margin_above_the_slow_threshold() -> None:
    rule = VacuumRule(PC, INPUTS)
    assert rule.judge([39.0] * 3, 0.0).level == "slow"
    assert rule.judge([41.0] * 3, 0.1).level == "slow"  # within the hysteresis: still capped
    assert rule.judge([42.5] * 3, 0.2).level == "ok"
    assert rule.judge([41.0] * 3, 0.3).level == "ok"  # once lifted, 41 kPa is above the threshold


def test_rule_caps_at_once_when_unreadable_and_trips_after_the_configured_time() -> None:
    rule = VacuumRule(PC, INPUTS)
    assert rule.judge(None, 10.0, "no reply").level == "slow"
    assert rule.judge(None, 10.9, "no reply").level == "slow"
    v = rule.judge(None, 11.0, "no reply")
    assert v.level == "trip" and "unreadable for 1.0 s" in v.reason and "no reply" in v.reason
    assert rule.judge([41.0] * 3, 11.1).level == "slow"  # readable again, within the cap's hysteresis
    assert rule.judge([60.0] * 3, 11.2).level == "ok"
    assert rule.judge(None, 11.3, "x").level == "slow"  # and the unreadable time starts again
    assert rule.judge(None, 12.2, "x").level == "slow"


def test_watch_caps_then_stops_once_and_the_process_reason_names_the_pair(rig) -> None:
    io, clock, _carried, watch = rig
    assert watch.tick().level == "ok" and io.caps() == [] and io.stops() == []
    io.kpa = [60.0, 60.0, 35.0]
    watch.tick()
    assert io.caps() == [PC.vacuum_slow_scale]
    io.kpa = [60.0, 60.0, 20.0]
    for _ in range(5):
        clock.t += 0.1
        watch.tick()
    stops = io.stops()
    assert len(stops) == 1, "a trip is one stop, not one per look"
    assert stops[0].kind == "vacuum" and stops[0].source == "vacuum" and stops[0].value == 20.0
    assert "cup pair 3 (Vac_P3)" in stops[0].reason and stops[0].reason.endswith("in transport")
    assert watch.trips == 1


def test_watch_sends_its_cap_again_every_second_while_it_holds(rig) -> None:
    io, clock, _carried, watch = rig
    io.kpa = [38.0] * 3
    for _ in range(25):  # 2.4 s of looks at 10 Hz
        watch.tick()
        clock.t += 0.1
    assert io.caps() == [PC.vacuum_slow_scale] * 3


def test_watch_trips_again_on_a_resume_of_a_panel_that_still_leaks(rig) -> None:
    io, clock, carried, watch = rig
    io.kpa = [20.0] * 3
    watch.tick()
    carried[0] = ("transport", "fault")  # the process faulted on the stop
    clock.t += 0.1
    watch.tick()
    assert len(io.stops()) == 1
    carried[0] = ("transport", "transport")  # reset and resumed: still leaking
    clock.t += 0.1
    watch.tick()
    assert len(io.stops()) == 2


def test_watch_trips_once_per_episode_after_a_panel_before_was_set_down(rig) -> None:
    """A trip, the panel set down and the next one carried: its own trip is one stop too, not one per look."""
    io, clock, carried, watch = rig
    io.kpa = [20.0] * 3
    watch.tick()
    carried[0] = ("transport", "fault")
    watch.tick()
    carried[0] = None  # set down, the job went on without it
    watch.tick()
    carried[0] = ("transport", "transport")  # the next panel, leaking too
    for _ in range(5):
        clock.t += 0.1
        watch.tick()
    assert len(io.stops()) == 2


def test_watch_in_teleop_caps_but_lets_the_operator_set_the_panel_down(rig) -> None:
    io, _clock, carried, watch = rig
    carried[0] = ("transport", "teleop")
    io.kpa = [10.0] * 3
    v = watch.tick()
    assert v.level == "slow" and "teleop" in v.reason
    assert io.stops() == [] and io.caps() == [PC.vacuum_slow_scale]


def test_watch_lifts_its_cap_when_no_panel_is_carried_and_reads_nothing(rig) -> None:
    io, _clock, carried, watch = rig
    io.kpa = [35.0] * 3
    watch.tick()
    carried[0] = None  # released and retreated
    io.down = "bus"  # nothing is read while no panel is carried
    assert watch.tick().level == "ok"
    assert io.caps() == [PC.vacuum_slow_scale, 1.0]


@pytest.mark.parametrize("down", ["bus", "rws"])
def test_watch_stops_the_robot_when_the_vacuum_cannot_be_read(rig, down: str) -> None:
    io, clock, _carried, watch = rig
    io.down = down
    watch.tick()
    assert io.caps() == [PC.vacuum_slow_scale] and io.stops() == []
    clock.t += PC.vacuum_unreadable_s
    watch.tick()
    (stop,) = io.stops()
    assert "unreadable" in stop.reason and ("no reply" in stop.reason or "cannot reach" in stop.reason)


def test_config_refuses_thresholds_out_of_order() -> None:
    from services.common import config

    with pytest.raises(config.ConfigError, match="vacuum_trip_kpa < vacuum_slow_kpa"):
        config.load(environ={"CELL__PROCESS__VACUUM_SLOW_KPA": "25"})
