"""The robot process's own settings (ROS parameters beside the controller's)."""

from __future__ import annotations

from dataclasses import dataclass

from colcos_interfaces_py.settings import setting


@dataclass(frozen=True, kw_only=True)
class RobotRuntime:
    """How one robot process runs: its identity and its safety timeout (its control period
    is the world's, ``WorldConfig.dt``, from the ``--config`` it shares with the arena)."""

    seed: int = setting(1, "trial seed: the robot's random stream is robot_rng(seed, index)",
                        lo=0, hi=2 ** 63 - 1, source="the run's seed")
    index: int = setting(0, "robot number n of robot_n (0: taken from the namespace)",
                         lo=0, hi=100000, source="deploy.sh")
    hold_after_s: float = setting(2.0, "wall-clock seconds without a reading after which "
                                  "the robot sends one zero command and holds still (0: "
                                  "never); its stamp answers no reading, so a live arena "
                                  "ignores it", lo=0.0, hi=3600.0,
                                  source="chosen: the arena's response_timeout_s")
    fault_stall_at_s: float = setting(0.0, "test-only fault: from the reading stamped at "
                                      "this sim time on, the callback stalls while the "
                                      "process lives (0: off)", lo=0.0, hi=1e9,
                                      source="tests (fault injection)")
