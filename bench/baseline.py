"""The speed baseline: the same model as a straightforward per-robot Python loop.

One object per robot, scalar ``math`` for everything (field sums, sensors, the FSM, motion,
contacts), as one would first write it. It starts from the engine's initial poses and draws
each robot's uniforms from the same stream, so it follows the engine's trajectory until
rounding differences (``math.exp`` against numpy's) grow; ``bench_engine.py`` prints how
far apart they are after the compared steps. It is only a yardstick: the project's model
is the numpy code in ``src/``.
"""

from __future__ import annotations

import math

import numpy as np

from colcos_arena import placement
from colcos_interfaces_py.world import PheromoneConfig, Sensing, WorldConfig
from colcos_arena.field import cutoff_m
from colcos_interfaces_py.seeding import robot_rng
from colcos_interfaces_py.spec import ADC_MAX, SENSOR_ANGLES_RAD, RobotSpec
from colcos_robot.controller import State

TAU = 2.0 * math.pi


def wrap(a: float) -> float:
    a = (a + math.pi) % TAU - math.pi
    return a - TAU if a >= math.pi else a


def gauss(dx: float, dy: float, p: PheromoneConfig) -> float:
    sx, sy = p.sigma_x_m, p.sigma_y_m
    return p.k / (TAU * sx * sy) * math.exp(-dx * dx / (2 * sx * sx)) * math.exp(
        -dy * dy / (2 * sy * sy))


class Robot:
    def __init__(self, pose: np.ndarray, rng: np.random.Generator) -> None:
        self.x, self.y, self.th = (float(v) for v in pose)
        self.rng = rng
        self.state = State.START
        self.turn_left = 0.0
        self.timer = 0.0
        self.left = self.right = 0.0
        self.released = False


class LoopWorld:
    def __init__(self, config: WorldConfig, seed: int, spec: RobotSpec) -> None:
        from colcos_interfaces_py.settings import replace_path
        self.cfg, self.spec = config, spec
        poses = placement.initial_poses(replace_path(config, "trial.seed", seed, "world"), spec)
        self.robots = [Robot(p, robot_rng(seed, i + 1)) for i, p in enumerate(poses)]
        self.goals = [tuple(float(v) for v in g) for g in placement.goal_positions(config)]
        self.releases: list[tuple[float, float]] = []  # in the order they were made

    # --- sensing -------------------------------------------------------------------
    def level(self, x: float, y: float, sources: list[tuple[float, float]],
              p: PheromoneConfig) -> float:
        reach2 = cutoff_m(p) ** 2
        total = 0.0
        for sx, sy in sources:
            dx, dy = x - sx, y - sy
            if dx * dx + dy * dy <= reach2:
                total += gauss(dx, dy, p)
        return 255.0 * total

    def colours(self, r: Robot) -> list[tuple[float, float]]:
        cfg, spec, arena = self.cfg, self.spec, self.cfg.arena
        out = []
        for a in SENSOR_ANGLES_RAD:
            x = r.x + spec.sensor_offset_m * math.cos(r.th + a)
            y = r.y + spec.sensor_offset_m * math.sin(r.th + a)
            if cfg.trial.sensing is Sensing.SCREEN:
                px, py = arena.width_m / arena.pixels_x, arena.height_m / arena.pixels_y
                col = min(max(math.floor(x / px), 0), arena.pixels_x - 1)
                row = min(max(math.floor((arena.height_m - y) / py), 0), arena.pixels_y - 1)
                x, y = (col + 0.5) * px, arena.height_m - (row + 0.5) * py
            blue = self.level(x, y, self.goals, cfg.attractive)
            red = self.level(x, y, self.releases, cfg.repellent) if cfg.repellent.enabled else 0.0
            if cfg.trial.sensing is Sensing.SCREEN:
                blue, red = math.floor(min(blue, 255.0)), math.floor(min(red, 255.0))
            else:
                blue, red = min(blue, spec.max_level), min(red, spec.max_level)
            counts = [min(max(round(v * spec.counts_per_level), 0), ADC_MAX) for v in (blue, red)]
            out.append((counts[0] / spec.counts_per_level, counts[1] / spec.counts_per_level))
        return out

    def ranges(self, r: Robot) -> list[float]:
        spec, arena = self.spec, self.cfg.arena
        out = []
        for beam in spec.proximity_angles_rad:
            best = math.inf
            for o in self.robots:
                if o is r:
                    continue
                gap = max(math.hypot(o.x - r.x, o.y - r.y) - 2 * spec.radius_m, 0.0)
                bearing = wrap(math.atan2(o.y - r.y, o.x - r.x) - r.th)
                if abs(wrap(bearing - beam)) <= spec.proximity_half_width_rad:
                    best = min(best, gap)
            for normal, dist in ((math.pi, r.x), (0.0, arena.width_m - r.x),
                                 (-math.pi / 2, r.y), (math.pi / 2, arena.height_m - r.y)):
                off = max(abs(wrap(wrap(normal - r.th) - beam)) - spec.proximity_half_width_rad, 0.0)
                if off < math.pi / 2:
                    best = min(best, max(dist / math.cos(off) - spec.radius_m, 0.0))
            out.append(best if best <= spec.proximity_range_m else math.inf)
        return out

    # --- the robot's controller ----------------------------------------------------
    def control(self, r: Robot, colours: list[tuple[float, float]], ranges: list[float],
                u: np.ndarray) -> bool:
        p, spec, dt = self.cfg.controller, self.spec, self.cfg.dt
        a = [c[0] for c in colours]
        rep = [c[1] for c in colours]
        a_mean = sum(a) / 4.0
        mode = r.state
        moving = mode in (State.START, State.WANDER, State.GUIDED, State.AVOID_STRAIGHT)
        seeking = mode in (State.START, State.WANDER, State.GUIDED)
        stop_now = seeking and a_mean >= p.stop_threshold
        near_i = min(range(len(ranges)), key=lambda k: ranges[k])
        near = moving and not stop_now and ranges[near_i] <= p.avoid_range_m
        release = mode == State.STOPPING
        if stop_now or mode in (State.STOPPING, State.STOPPED):
            r.state = (State.STOPPING if p.release else State.STOPPED) if stop_now else State.STOPPED
            r.left = r.right = 0.0
            return release
        if near or mode == State.AVOID_TURN:
            if near:
                side = math.copysign(1.0, spec.proximity_angles_rad[near_i]) if \
                    spec.proximity_angles_rad[near_i] != 0 else (1.0 if u[3] < 0.5 else -1.0)
                r.turn_left = -side * (p.avoid_turn_min_rad + u[2] * (
                    p.avoid_turn_max_rad - p.avoid_turn_min_rad))
                r.state = State.AVOID_TURN
            rate = math.copysign(min(p.max_turn_rate_rad_s, abs(r.turn_left) / dt), r.turn_left)
            half = rate * spec.wheel_base_m / 2.0
            if abs(r.turn_left - rate * dt) <= 1e-9:
                r.state, r.timer = State.AVOID_STRAIGHT, p.avoid_straight_s
            r.turn_left -= rate * dt
            r.left, r.right = -half / spec.wheel_radius_m, half / spec.wheel_radius_m
            return False
        if mode == State.AVOID_STRAIGHT:
            r.timer -= dt
            if r.timer <= 1e-9:
                r.state = State.WANDER
            self.drive(r, 0.0)
            return False
        if a_mean >= p.guide_threshold:
            def unit(v: list[float]) -> tuple[float, float]:
                gx, gy = v[1] - v[3], v[0] - v[2]
                n = math.hypot(gx, gy)
                return (gx / n, gy / n) if n > 0 else (0.0, 0.0)
            ua, ur = unit(a), unit(rep)
            r_mean = sum(rep) / 4.0
            mx, my = a_mean * ua[0] - r_mean * ur[0], a_mean * ua[1] - r_mean * ur[1]
            r.state = State.GUIDED
            self.drive(r, math.atan2(my, mx))
            return False
        if mode == State.GUIDED:
            r.turn_left = 0.0
        if u[0] < -math.expm1(-dt / p.wander_interval_s):
            r.turn_left = (2.0 * u[1] - 1.0) * p.wander_turn_max_rad
        r.state = State.WANDER
        turn_rate = self.drive(r, r.turn_left)
        r.turn_left -= turn_rate * dt
        return False

    def drive(self, r: Robot, error: float) -> float:
        p, spec = self.cfg.controller, self.spec
        cap = p.max_turn_rate_rad_s * spec.wheel_base_m / 2.0
        diff = min(max(p.turn_gain_m_s_rad * error, -cap), cap)
        r.left = (p.base_speed_m_s - diff) / spec.wheel_radius_m
        r.right = (p.base_speed_m_s + diff) / spec.wheel_radius_m
        return 2.0 * diff / spec.wheel_base_m

    # --- physics -------------------------------------------------------------------
    def advance(self) -> None:
        spec, dt, arena = self.spec, self.cfg.dt, self.cfg.arena
        rad = spec.radius_m
        old = [(r.x, r.y) for r in self.robots]
        for r in self.robots:
            rim_l, rim_r = r.left * spec.wheel_radius_m, r.right * spec.wheel_radius_m
            v = (rim_l + rim_r) / 2.0
            w = (rim_r - rim_l) / spec.wheel_base_m
            th = r.th + w * dt
            if abs(w) > 1e-12:
                r.x += v / w * (math.sin(th) - math.sin(r.th))
                r.y -= v / w * (math.cos(th) - math.cos(r.th))
            else:
                r.x += v * dt * math.cos(r.th)
                r.y += v * dt * math.sin(r.th)
            r.th = wrap(th)
            r.x = min(max(r.x, rad), arena.width_m - rad)
            r.y = min(max(r.y, rad), arena.height_m - rad)
        for _ in range(100):
            pushes = [[0.0, 0.0] for _ in self.robots]
            hit = False
            for i, a in enumerate(self.robots):
                for j, b in enumerate(self.robots):
                    if i == j:
                        continue
                    dx, dy = a.x - b.x, a.y - b.y
                    d = math.hypot(dx, dy)
                    overlap = 2 * rad - d
                    if overlap <= 0:
                        continue
                    hit = True
                    fixed_i = a.left == 0 and a.right == 0
                    fixed_j = b.left == 0 and b.right == 0
                    share = 0.0 if fixed_i else (1.0 if fixed_j else 0.5)
                    ux, uy = (dx / d, dy / d) if d > 1e-15 else (-math.copysign(1, j - i), 0.0)
                    pushes[i][0] += share * (overlap + 2e-10) * ux
                    pushes[i][1] += share * (overlap + 2e-10) * uy
            if not hit:
                return
            for r, (px, py) in zip(self.robots, pushes):
                r.x = min(max(r.x + px, rad), arena.width_m - rad)
                r.y = min(max(r.y + py, rad), arena.height_m - rad)
        for r, (x, y) in zip(self.robots, old):
            r.x, r.y = x, y

    def step(self) -> None:
        readings = [(self.colours(r), self.ranges(r)) for r in self.robots]
        for i, (r, (colours, ranges)) in enumerate(zip(self.robots, readings)):
            u = r.rng.random(4)
            if self.control(r, colours, ranges, u) and not r.released and \
                    r.left == 0 and r.right == 0 and self.cfg.repellent.enabled:
                r.released = True
                self.releases.append((r.x, r.y))
        self.judge()
        self.advance()

    def judge(self) -> bool:
        """Every goal holds exactly one released robot (nearest goal within tolerance)."""
        held = [0] * len(self.goals)
        for r in self.robots:
            if r.released:
                d, g = min((math.hypot(r.x - gx, r.y - gy), g)
                           for g, (gx, gy) in enumerate(self.goals))
                if d <= self.cfg.trial.success_tolerance_m:
                    held[g] += 1
        return all(h == 1 for h in held)

    def poses(self) -> np.ndarray:
        return np.array([(r.x, r.y, r.th) for r in self.robots])
