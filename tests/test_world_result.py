"""result.json's typed record: steps kept, seconds derived once, the file read back equal."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from colcos_arena import result
from colcos_arena.errors import ResultError
from colcos_arena.trial import Simulation
from colcos_experiments import engine
from colcos_interfaces_py.world import load

KEYS = ["success", "reason", "failure", "phase", "seed", "mode", "timing", "sensing",
        "finishing_time_s", "sim_time_s", "t_out_s", "control_period_s", "image_period_s",
        "interrupted", "arena", "pheromones", "robots", "goals"]
ROBOT_KEYS = ["name", "state", "stop_time_s", "release_time_s", "position", "heading", "goal",
              "released", "responsive", "lost_time_s", "rejoined_time_s"]


def _sim() -> Simulation:
    """Two robots of the default world, seed 1: a success."""
    return engine.run(load(None, {"robots.count": 2}), [1]).sim


def _record() -> result.TrialRecord:
    return result.trial_record(_sim(), 0)


def test_seconds_are_steps_of_the_control_period_to_the_nanosecond() -> None:
    assert result.seconds(17, 0.2) == 3.4
    assert result.seconds(0, 0.2) == 0.0
    assert result.seconds(None, 0.2) is None
    record = _record()
    assert record.success and record.finish_step is not None
    assert record.finishing_time_s == round(record.finish_step * 0.2, 9)
    assert record.sim_time_s == round(record.sim_step * 0.2, 9)
    robot = record.robots[0]
    assert record.to_json()["robots"][0]["release_time_s"] == record.seconds(robot.release_step)


def test_the_file_has_the_schemas_keys_in_order_and_reads_back_equal(tmp_path: Path) -> None:
    record = result.trial_record(_sim(), 0, robots_present=("robot_1",),
                                 counters=result.ArenaCounters(1.5, 2.25, 3, 4, {"x": 1}))
    path = result.write(record, tmp_path)
    data = json.loads(path.read_text(encoding="utf-8"))
    assert list(data) == KEYS + ["robots_present", "wall_time_s", "real_time_factor",
                                 "late_commands", "resent_readings", "rejected_messages"]
    assert [list(r) for r in data["robots"]] == [ROBOT_KEYS, ROBOT_KEYS]
    assert (data["robots_present"], data["rejected_messages"]) == (["robot_1"], {"x": 1})
    back = result.load(tmp_path)
    assert back == record
    result.write(back, tmp_path / "again")
    assert (tmp_path / "again" / "result.json").read_bytes() == path.read_bytes()
    assert result.reproducible_part(data) == {k: data[k] for k in KEYS + ["robots_present"]}


def test_a_record_without_the_later_fields_reads_with_their_defaults(tmp_path: Path) -> None:
    data = _record().to_json()
    del data["image_period_s"], data["pheromones"]["species"]
    for robot in data["robots"]:
        del robot["rejoined_time_s"]
    (tmp_path / "result.json").write_text(json.dumps(data), encoding="utf-8")
    back = result.load(tmp_path / "result.json")
    assert (back.image_period_s, back.species) == (1.0, ())
    assert [r.rejoin_step for r in back.robots] == [None, None]


def test_a_record_of_another_schema_is_refused_naming_the_field() -> None:
    with pytest.raises(KeyError, match="finishing_time_s"):
        result.TrialRecord.from_json({"success": True, "reason": "r", "seed": 1})
    data = _record().to_json()
    data["phase"] = "later"
    with pytest.raises(ValueError, match="phase 'later': expected one of trial, start-up, launch"):
        result.TrialRecord.from_json(data)
    with pytest.raises(ValueError, match="phase 'later'"):
        result.trial_record(_sim(), 0, phase="later")


@pytest.mark.parametrize("change, field", [
    (lambda d: d.pop("seed"), "'seed'"),
    (lambda d: d["arena"].update(width_m=-1.0), "arena.width_m"),  # a ConfigError inside
    (lambda d: d.update(timing="sometimes"), "'sometimes' is not a valid Timing"),
])
def test_load_refuses_another_schema_as_a_result_error_naming_the_file_and_field(
        tmp_path, change, field) -> None:
    data = _record().to_json()
    change(data)
    path = tmp_path / "result.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(ResultError) as err:
        result.load(tmp_path)
    assert str(err.value).startswith(f"{str(path)!r} is not a result.json of this schema "
                                     "(docs/interfaces.md): missing or malformed ")
    assert field in str(err.value)
    assert isinstance(err.value, ValueError)


def test_load_refuses_json_that_is_no_object(tmp_path) -> None:
    (tmp_path / "result.json").write_text("[1, 2]", encoding="utf-8")
    with pytest.raises(ResultError, match=r"holds list: expected an object"):
        result.load(tmp_path)
