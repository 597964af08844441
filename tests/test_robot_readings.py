"""The robot's pairing of colour_sensors and proximity into readings, each answered once."""

from __future__ import annotations

from colcos_robot.readings import KEEP_PENDING, ReadingPairer

DT = 200_000_000


def feed(pairer: ReadingPairer, stamps: list[int]) -> list[int]:
    """Both halves of each stamp in turn; the stamps handed out as new readings."""
    out = []
    for stamp in stamps:
        for kind in ("colour", "proximity"):
            reading = pairer.add(stamp, kind, f"{kind}@{stamp}")
            if reading is not None:
                assert reading == (stamp, {"colour": f"colour@{stamp}",
                                           "proximity": f"proximity@{stamp}"})
                out.append(reading[0])
    return out


def test_each_stamp_is_handed_out_once_and_repeats_are_dropped():
    pairer = ReadingPairer()
    assert feed(pairer, [0, 0, DT, DT, DT, 2 * DT]) == [0, DT, 2 * DT]
    assert (pairer.last, pairer.clock_jumps, pairer.pending) == (2 * DT, 0, {})


def test_a_repeat_interleaved_with_its_original_is_dropped():
    pairer = ReadingPairer()
    assert pairer.add(0, "colour", "c0") is None
    assert pairer.add(0, "colour", "c0 again") is None
    assert pairer.add(0, "proximity", "p0") == (0, {"colour": "c0 again", "proximity": "p0"})
    assert pairer.add(0, "proximity", "p0 again") is None
    assert pairer.pending == {}


def test_a_half_is_kept_until_its_partner_comes_and_older_halves_are_dropped():
    pairer = ReadingPairer()
    assert pairer.add(DT, "colour", "c1") is None
    assert pairer.add(2 * DT, "colour", "c2") is None
    assert pairer.add(2 * DT, "proximity", "p2") == (2 * DT, {"colour": "c2", "proximity": "p2"})
    assert pairer.pending == {}
    assert pairer.add(2 * DT, "colour", "again") is None  # a half of an answered reading


def test_unpaired_halves_are_bounded():
    pairer = ReadingPairer()
    for k in range(KEEP_PENDING + 5):
        pairer.add(k * DT, "colour", k)
    assert sorted(pairer.pending) == [k * DT for k in range(5, KEEP_PENDING + 5)]


def test_a_far_future_stamp_does_not_silence_the_robot():
    """Regression: one reading stamped far ahead made the robot drop every later one."""
    pairer = ReadingPairer()
    assert feed(pairer, [DT, 10**18, 2 * DT, 3 * DT]) == [DT, 10**18, 2 * DT, 3 * DT]
    assert pairer.clock_jumps == 1


def test_a_new_trial_from_zero_is_answered_in_full():
    pairer = ReadingPairer()
    assert feed(pairer, [0, DT, 2 * DT, 0, DT, 2 * DT, 3 * DT]) == [
        0, DT, 2 * DT, 0, DT, 2 * DT, 3 * DT]
    assert pairer.clock_jumps == 1


def test_at_a_clock_jump_halves_that_came_before_it_are_dropped_and_later_ones_kept():
    pairer = ReadingPairer()
    feed(pairer, [5 * DT])
    pairer.add(6 * DT, "colour", "old c6")  # the old timeline's, never completed
    pairer.add(0, "colour", "c0")
    pairer.add(DT, "colour", "c1")  # the new timeline's next half, before 0 completes
    assert pairer.add(0, "proximity", "p0") == (0, {"colour": "c0", "proximity": "p0"})
    assert list(pairer.pending) == [DT]
    assert pairer.add(DT, "proximity", "p1") == (DT, {"colour": "c1", "proximity": "p1"})
