"""Demonstrators: scripted controllers and the paper's RL expert, as policies `obs -> action`.

AL-STL starts from a handful of demonstrations *of varying optimality* (the paper: 5 per
task, some of them failures), so every expert here takes an `Optimality` knob that makes it
slower, noisier, take a detour, stop short of the goal or fail on purpose. `generate_demos`
(stlc.learn.demos) turns a task's `demos { count, successful }` into such a mix.

Scripted experts (`scripted_policy`), one per environment family:

- FrozenLake: breadth-first shortest paths on the map (`env.unwrapped.desc`); `detour`
  random safe moves first; failing: walk into the nearest hole, or wander until truncation.
- PandaReach: a proportional controller on desired_goal - achieved_goal.
- PandaPickAndPlace: approach above the cube, descend, close, lift and carry it to the
  target, reading the cube from `observation[7:10]` (panda-gym's layout, see
  stlc/envs/panda_gym_env.py and `stlc show tasks/pick_place.task`).
- robosuite Door (OSC_POSE): face the handle with the gripper horizontal, grasp the lever's
  tip, turn it down (unlatching the door) while rolling the wrist with it, pull along the
  door's arc. It reads the task's fields (`handle_pos`, `hinge_qpos`, ...) through the
  `TaskEnv`, which are the same values as the flat observation it is given.

The RL expert (`expert_rl`) is what the paper used: an SB3 agent of the task's algorithm
trained on the environment's *dense* reward (panda-gym `reward_type="dense"`, robosuite
`reward_shaping=True`, FrozenLake's own reward). torch and SB3 are imported only there, so
importing this module stays light.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

__all__ = [
    "FAIL_MODES",
    "Optimality",
    "Policy",
    "RLExpert",
    "dense_env_spec",
    "door_policy",
    "expert_rl",
    "family",
    "frozenlake_policy",
    "noisy",
    "pick_place_policy",
    "plan",
    "quiet_stdout",
    "reach_policy",
    "scripted_policy",
]

Policy = Callable[[Any], Any]


@dataclass(frozen=True)
class Optimality:
    """How good a demonstration should be. The default is the expert at its best.

    `gain`: multiplies the controller's gains (< 1: slower, longer demonstrations).
    `noise`: Gaussian action noise, as a fraction of the action range (continuous), or the
      probability of a random action (discrete).
    `detour`: FrozenLake: that many wasted moves before heading for the goal;
      Pick-and-Place and Door: a waypoint above the work (`detour` x 10 cm) on the way.
    `stop_short`: stop that far from the goal (metres; Door: radians of the hinge short of
      the success angle 0.3), a demonstration that gets close but fails.
    `fail`: fail on purpose, a mode of `FAIL_MODES` for the expert's family.
    """

    gain: float = 1.0
    noise: float = 0.0
    detour: int = 0
    stop_short: float = 0.0
    fail: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """Only the settings that differ from the optimal expert (so `{}` means optimal)."""
        default = Optimality()
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if getattr(self, f.name) != getattr(default, f.name)
        }

    @property
    def optimal(self) -> bool:
        return self == Optimality()


# The ways each family can fail on purpose (`Optimality.fail`).
FAIL_MODES: dict[str, tuple[str, ...]] = {
    "frozenlake": ("hole", "wander"),
    "reach": (),
    "pick_place": ("drop",),
    "door": ("no_unlatch",),
    "rl": ("random",),
}


def family(task: Any) -> str:
    """The scripted expert that fits a task's environment: frozenlake, reach, pick_place
    or door. Raises ValueError for an environment without one."""
    kind, env_id = task.env.kind, task.env.id
    if kind == "gymnasium" and env_id.startswith("FrozenLake"):
        return "frozenlake"
    if kind == "panda_gym" and env_id.startswith("PandaReach"):
        return "reach"
    if kind == "panda_gym" and env_id.startswith("PandaPickAndPlace"):
        return "pick_place"
    if kind == "robosuite" and env_id == "Door":
        return "door"
    raise ValueError(f"no scripted expert for {kind} `{env_id}` (use `source = expert`, the RL expert)")


# The optimality mix: successful demonstrations get worse one by one, failures cycle
# through the ways to fail. Each was checked to succeed (or fail) on the real env, with
# retries on other seeds for the rare exception (generate_demos does those).
_SUCCESS_PLANS: dict[str, tuple[Optimality, ...]] = {
    "frozenlake": (
        Optimality(),
        Optimality(detour=2),
        Optimality(detour=4),
        Optimality(detour=6),
        Optimality(detour=8),
    ),
    "reach": (
        Optimality(),
        Optimality(gain=0.4),
        Optimality(gain=0.6, noise=0.2),
        Optimality(gain=0.25),
        Optimality(noise=0.3),
    ),
    "pick_place": (
        Optimality(),
        Optimality(gain=0.6),
        Optimality(detour=1),
        Optimality(noise=0.15),
        Optimality(gain=0.5, noise=0.1),
    ),
    "door": (
        Optimality(),
        Optimality(gain=0.4),
        Optimality(noise=0.15),
        Optimality(detour=1),
        Optimality(gain=0.25, noise=0.1),
    ),
    "rl": (
        Optimality(),
        Optimality(noise=0.1),
        Optimality(noise=0.2),
        Optimality(noise=0.3),
        Optimality(noise=0.15),
    ),
}
_FAIL_PLANS: dict[str, tuple[Optimality, ...]] = {
    "frozenlake": (Optimality(fail="hole"), Optimality(fail="wander")),
    "reach": (Optimality(stop_short=0.1), Optimality(gain=0.5, stop_short=0.25)),
    "pick_place": (Optimality(stop_short=0.1), Optimality(fail="drop")),
    "door": (Optimality(stop_short=0.15), Optimality(fail="no_unlatch")),
    "rl": (Optimality(noise=1.0), Optimality(fail="random")),
}


def plan(fam: str, successful: int, failing: int) -> list[tuple[bool, Optimality]]:
    """The demonstrations to make: (should succeed, knob), successes first."""
    wins, losses = _SUCCESS_PLANS[fam], _FAIL_PLANS[fam]
    return [(True, wins[i % len(wins)]) for i in range(successful)] + [
        (False, losses[i % len(losses)]) for i in range(failing)
    ]


def noisy(policy: Policy, action_space: Any, noise: float, rng: np.random.Generator) -> Policy:
    """`policy` with Gaussian noise (a fraction of the action range; Box) or random actions
    with probability `noise` (Discrete). Noise 0 returns `policy` itself."""
    if noise <= 0:
        return policy
    if hasattr(action_space, "n"):
        n = int(action_space.n)

        def discrete(obs: Any) -> Any:
            return int(rng.integers(n)) if rng.random() < noise else policy(obs)

        return discrete
    low, high = np.asarray(action_space.low), np.asarray(action_space.high)
    scale = (high - low) / 2

    def box(obs: Any) -> Any:
        a = np.asarray(policy(obs), dtype=np.float64)
        return np.clip(a + rng.normal(0.0, noise, a.shape) * scale, low, high).astype(np.float32)

    return box


# ---------------------------------------------------------------------------------------
# FrozenLake

_MOVES = ((0, -1), (1, 0), (0, 1), (-1, 0))  # FrozenLake's actions: left, down, right, up


def _lake(desc: Any) -> list[str]:
    return ["".join(c.decode() if isinstance(c, bytes) else str(c) for c in row) for row in desc]


def _step(lake: list[str], s: int, a: int) -> int:
    ncol = len(lake[0])
    r, c = divmod(s, ncol)
    dr, dc = _MOVES[a]
    r2, c2 = min(max(r + dr, 0), len(lake) - 1), min(max(c + dc, 0), ncol - 1)
    return r2 * ncol + c2


def _tile(lake: list[str], s: int) -> str:
    r, c = divmod(s, len(lake[0]))
    return lake[r][c]


def _distances(lake: list[str], targets: str) -> np.ndarray:
    """Steps from every tile to the nearest tile in `targets` ('G' or 'H'), moving only
    over frozen tiles (S, F) on the way; inf where none can be reached."""
    n = len(lake) * len(lake[0])
    dist = np.full(n, np.inf)
    queue: deque[int] = deque()
    for s in range(n):
        if _tile(lake, s) in targets:
            dist[s] = 0
            queue.append(s)
    while queue:
        s = queue.popleft()
        for p in range(n):  # predecessors: tiles one move away that are not terminal
            if _tile(lake, p) in "HG" or not np.isinf(dist[p]):
                continue
            if any(_step(lake, p, a) == s for a in range(4)):
                dist[p] = dist[s] + 1
                queue.append(p)
    return dist


def frozenlake_policy(desc: Any, opt: Optimality, rng: np.random.Generator) -> Policy:
    """A FrozenLake demonstrator on the map `desc` (deterministic lake).

    Optimal: a shortest path to G (breadth-first, ties broken by action order, so the
    optimal demonstration is always the same). `detour=k`: first k random moves that do
    not bring G closer (onto frozen tiles, or against a wall). `fail="hole"`: the shortest
    way into the nearest hole; `fail="wander"`: random safe moves, never onto G, until the
    time limit truncates the episode. `noise`: a random action with that probability."""
    lake = _lake(desc)
    to_goal, to_hole = _distances(lake, "G"), _distances(lake, "H")
    left = [int(opt.detour)]

    def detour_moves(s: int) -> list[int]:
        """Moves onto frozen tiles that do not bring the goal closer (a wall bump counts)."""
        safe = [a for a in range(4) if _tile(lake, _step(lake, s, a)) in "SF"]
        wasteful = [a for a in safe if to_goal[_step(lake, s, a)] >= to_goal[s]]
        return wasteful or safe

    def safe_moves(s: int) -> list[int]:
        return [a for a in range(4) if _step(lake, s, a) != s and _tile(lake, _step(lake, s, a)) in "SF"]

    def greedy(s: int, dist: np.ndarray) -> int:
        return min(range(4), key=lambda a: (dist[_step(lake, s, a)], a))

    def policy(obs: Any) -> int:
        s = int(obs)
        if opt.fail == "hole":
            return greedy(s, to_hole)
        if opt.fail == "wander":
            moves = safe_moves(s)
            return int(rng.choice(moves)) if moves else 0
        if left[0] > 0:
            left[0] -= 1
            moves = detour_moves(s)
            return int(rng.choice(moves)) if moves else greedy(s, to_goal)
        return greedy(s, to_goal)

    from gymnasium import spaces

    return noisy(policy, spaces.Discrete(4), opt.noise, rng)


# ---------------------------------------------------------------------------------------
# panda-gym

# panda-gym's `ee` control moves the end effector by action * 0.05 m per step: a gain of 10
# closes half the remaining distance each step.
_PANDA_GAIN = 10.0


def _clip(a: np.ndarray) -> np.ndarray:
    return np.clip(a, -1.0, 1.0).astype(np.float32)


def _box(size: int) -> Any:
    from gymnasium import spaces

    return spaces.Box(-1.0, 1.0, (size,), np.float32)


def reach_policy(opt: Optimality, rng: np.random.Generator) -> Policy:
    """PandaReach (`ee` control): move the end effector toward the target,
    action = gain * (desired_goal - achieved_goal), clipped to [-1, 1].
    `stop_short=s`: aim at the point s metres from the target on the side the arm starts
    from, so the demonstration ends close but not within the 5 cm success radius."""
    aim: list[np.ndarray] = []

    def policy(obs: Any) -> np.ndarray:
        ee, goal = np.asarray(obs["achieved_goal"], float), np.asarray(obs["desired_goal"], float)
        if not aim:
            away = ee - goal
            norm = float(np.linalg.norm(away))
            unit = away / norm if norm > 1e-9 else np.array([0.0, 0.0, 1.0])
            aim.append(goal + opt.stop_short * unit)
        return _clip(_PANDA_GAIN * opt.gain * (aim[0] - ee))

    return noisy(policy, _box(3), opt.noise, rng)


def pick_place_policy(opt: Optimality, rng: np.random.Generator) -> Policy:
    """PandaPickAndPlace (`ee` control): the standard script. Reads the end effector
    (`observation[0:3]`), the finger width (`[6]`) and the cube (`[7:10]`; also
    `achieved_goal`) from panda-gym's observation.

    1 above the cube (4 cm) with the gripper open; 2 down to it; 3 close for 3 steps;
    4 carry the cube to the target (with `detour`, first up to `detour` x 10 cm above
    the cube). `stop_short=s`: carry it to s metres from the target, on the side it came
    from. `fail="drop"`: open the gripper as soon as the cube is lifted."""
    state = {"phase": 0, "t": 0}
    aim: list[np.ndarray] = []
    k = _PANDA_GAIN * opt.gain

    def policy(obs: Any) -> np.ndarray:
        o = np.asarray(obs["observation"], float)
        goal = np.asarray(obs["desired_goal"], float)
        ee, cube = o[0:3], o[7:10]
        a = np.zeros(4)
        if state["phase"] == 0:  # above the cube, open
            target = cube + [0.0, 0.0, 0.04]
            a[:3], a[3] = k * (target - ee), 1.0
            if np.linalg.norm((target - ee)[:2]) < 0.01 and abs(target[2] - ee[2]) < 0.02:
                state["phase"] = 1
        elif state["phase"] == 1:  # down to it
            a[:3], a[3] = k * (cube - ee), 1.0
            if np.linalg.norm(cube - ee) < 0.01:
                state["phase"], state["t"] = 2, 0
        elif state["phase"] == 2:  # close
            a[:3], a[3] = k * (cube - ee), -1.0
            state["t"] += 1
            if state["t"] >= 3:
                state["phase"] = 3 if opt.detour > 0 else 4
                away = cube - goal
                norm = float(np.linalg.norm(away))
                aim.append(goal + opt.stop_short * (away / norm if norm > 1e-9 else np.zeros(3)))
                aim.append(cube + [0.0, 0.0, 0.1 * opt.detour])
        elif state["phase"] == 3:  # detour: straight up first
            a[:3], a[3] = k * (aim[1] - cube), -1.0
            if abs(aim[1][2] - cube[2]) < 0.02:
                state["phase"] = 4
        else:  # carry
            a[:3], a[3] = k * (aim[0] - cube), -1.0
            if opt.fail == "drop" and cube[2] > 0.04:
                a[3] = 1.0
        return _clip(a)

    return noisy(policy, _box(4), opt.noise, rng)


# ---------------------------------------------------------------------------------------
# robosuite Door

# The door of robosuite's DoorObject (models/assets/objects/door_lock.xml): the handle site
# sits at (-0.05, -0.10) from the door body's origin in the door's frame; the door's
# outward normal (toward the robot) is the door frame's -y axis.
_HANDLE_IN_DOOR = (-0.05, -0.10)
# OSC_POSE's deltas at action 1: 5 cm and 0.5 rad (its output_max).
_OSC_POS, _OSC_ROT = 0.05, 0.5
# The lever is 15 cm long with the handle site at 12.5 cm from the pivot: hold it 3.5 cm
# further in.
_GRIP_INSET = 0.035
# The latch clears the frame only when the handle is turned past about 1.3 rad (its range
# ends at pi/2); short of that the door opens about 0.05 rad and stops.
_UNLATCHED = 1.45


def door_policy(env: Any, opt: Optimality, rng: np.random.Generator) -> Policy:
    """robosuite Door, Panda with OSC_POSE (delta position and axis-angle in the base
    frame, gripper: -1 open, 1 close). Reads the fields of `env` (a stack around a
    `stlc.envs.TaskEnv`) at each call: the end effector, the handle, the door, the
    hinge and handle angles.

    1 face the handle 12 cm in front of it, the gripper horizontal (pointing at the door,
    fingers closing vertically), open; 2 move onto the lever, 3.5 cm in from the handle
    site; 3 close for 8 steps; 4 push the lever down, rolling the wrist with it, until
    the handle is turned 1.45 rad (the latch clears the frame past about 1.3); 5 pull
    along the door's normal, which turns with the hinge, keeping the handle down. The
    door opens past 0.3 rad after about 110 steps of 500 (20 of 20 seeds).

    `gain` (<= 1) caps the speed of the approach, a fraction of OSC's largest step;
    `detour`: first up `detour` x 10 cm above the handle; `stop_short=s`: hold the door
    once the hinge reaches 0.3 - s;
    `fail="no_unlatch"`: pull without turning the handle (the latch holds the door)."""
    from scipy.spatial.transform import Rotation

    from ..envs import find_task_env

    task_env = find_task_env(env)
    state: dict[str, Any] = {"phase": 0, "t": 0}

    def fields() -> dict[str, np.ndarray]:
        return task_env.fields(
            ["robot0_eef_pos", "robot0_eef_quat", "handle_pos", "door_pos", "hinge_qpos", "handle_qpos"]
        )

    def setup(f: dict[str, np.ndarray]) -> None:
        """The door's yaw, from where the handle is (the door starts closed)."""
        d = (f["handle_pos"] - f["door_pos"])[:2]
        state["psi"] = float(np.arctan2(d[1], d[0]) - np.arctan2(_HANDLE_IN_DOOR[1], _HANDLE_IN_DOOR[0]))
        state["r0"] = Rotation.from_quat(f["robot0_eef_quat"])  # robosuite quats are xyzw
        state["high"] = f["handle_pos"] + [0.0, 0.0, 0.1 * opt.detour]

    def normal(hinge: float) -> np.ndarray:
        a = state["psi"] + hinge
        return np.array([np.sin(a), -np.cos(a), 0.0])

    def grip_point(handle: np.ndarray, hinge: float, turned: float) -> np.ndarray:
        """Where to hold the lever: `_GRIP_INSET` from the handle site toward the pivot (the
        site is 2.5 cm from the lever's end, too near to hold it while pulling)."""
        a = state["psi"] + hinge
        along = np.array([np.cos(a), np.sin(a), 0.0]) * np.cos(turned) - np.array([0.0, 0.0, np.sin(turned)])
        return handle - _GRIP_INSET * along

    def grasp_rotation(hinge: float, turned: float) -> Any:
        """The gripper pointing at the door (turning with the hinge), rolled with the lever."""
        facing = (
            Rotation.from_euler("z", state["psi"] - np.pi + hinge)
            * Rotation.from_euler("x", -np.pi / 2)
            * state["r0"]
        )
        return Rotation.from_rotvec(-normal(hinge) * turned) * facing

    def command(
        f: dict[str, np.ndarray], target: np.ndarray, rot: Any, grip: float, speed: float = 1.0
    ) -> np.ndarray:
        a = np.zeros(7)
        a[:3] = np.clip((target - f["robot0_eef_pos"]) / _OSC_POS, -speed, speed)
        err = (rot * Rotation.from_quat(f["robot0_eef_quat"]).inv()).as_rotvec()
        a[3:6] = np.clip(err / _OSC_ROT, -speed, speed)
        a[6] = grip
        return a

    def policy(obs: Any) -> np.ndarray:
        f = fields()
        if "psi" not in state:
            setup(f)
        eef = f["robot0_eef_pos"]
        hinge, turned = float(f["hinge_qpos"]), float(f["handle_qpos"])
        n = normal(hinge)
        handle = grip_point(f["handle_pos"], hinge, turned)
        phase = state["phase"]
        # `gain` caps the speed of the moves in free space (phases 0-2) rather than scaling
        # the gains: OSC's force follows the commanded delta, so weak gains would stall at
        # the phase thresholds, and against the latch spring and the hinge friction.
        speed = min(1.0, opt.gain)
        if phase == 0:  # detour: up above the handle first
            a = command(f, state["high"], state["r0"], -1.0, speed)
            if opt.detour == 0 or np.linalg.norm(state["high"] - eef) < 0.03:
                state["phase"] = 1
        elif phase == 1:  # face the handle
            rot = grasp_rotation(0.0, 0.0)
            target = handle + 0.12 * n
            a = command(f, target, rot, -1.0, speed)
            angle = (rot * Rotation.from_quat(f["robot0_eef_quat"]).inv()).magnitude()
            if np.linalg.norm(target - eef) < 0.015 and angle < 0.1:
                state["phase"] = 2
        elif phase == 2:  # onto the tip of the lever
            a = command(f, handle, grasp_rotation(0.0, 0.0), -1.0, speed)
            if np.linalg.norm(handle - eef) < 0.01:
                state["phase"], state["t"] = 3, 0
        elif phase == 3:  # close
            a = command(f, handle, grasp_rotation(0.0, 0.0), 1.0)
            state["t"] += 1
            if state["t"] > 8:
                state["phase"] = 5 if opt.fail == "no_unlatch" else 4
        elif phase == 4:  # turn the handle down
            a = command(f, handle + [0.0, 0.0, -0.04], grasp_rotation(0.0, turned + 0.3), 1.0)
            if turned > _UNLATCHED:
                state["phase"] = 5
        else:  # pull the door open
            pull = 0.06 if hinge < 0.3 - opt.stop_short or opt.stop_short <= 0 else 0.0
            # Keep the handle down (the latch springs back) while pulling.
            rot = grasp_rotation(hinge, min(turned + 0.2, np.pi / 2))
            a = command(f, handle + pull * n + [0.0, 0.0, -0.01], rot, 1.0)
        return a.astype(np.float32)

    return noisy(policy, _box(7), opt.noise, rng)


def scripted_policy(task: Any, env: Any, opt: Optimality, rng: np.random.Generator) -> Policy:
    """A fresh scripted demonstrator for one episode of `env` (built by stlc.envs.make for
    `task`). Scripts keep a phase between calls, so make one per episode."""
    fam = family(task)
    if fam == "frozenlake":
        return frozenlake_policy(env.unwrapped.desc, opt, rng)
    if task.env.action_kind != "box" or task.env.options.get("control_type", "ee") != "ee":
        raise ValueError(f'the scripted {fam} expert needs end-effector control (`control_type = "ee"`)')
    if fam == "reach":
        return reach_policy(opt, rng)
    if fam == "pick_place":
        return pick_place_policy(opt, rng)
    if task.env.options.get("controller", "OSC_POSE") != "OSC_POSE":
        raise ValueError('the scripted Door expert needs `controller = "OSC_POSE"`')
    return door_policy(env, opt, rng)


# ---------------------------------------------------------------------------------------
# The RL expert


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """Silence the C-level stdout while an environment is built: PyBullet prints its
    renderer options ("argv[0]=--background_color_red=...") at every connection."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no file descriptor 1 (an embedded interpreter): nothing to silence
        yield
        return
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            yield
    finally:
        sys.stdout.flush()
        _flush_c_stdout()
        os.dup2(saved, 1)
        os.close(saved)


def _flush_c_stdout() -> None:
    """Flush C's stdio buffer (what PyBullet printed), so it goes to /dev/null now."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


def dense_env_spec(task: Any) -> Any:
    """The task's environment with its dense reward, for training the RL expert:
    panda-gym `reward_type="dense"`, robosuite `reward_shaping=True`; FrozenLake has only
    its own reward (1 on the goal)."""
    options = dict(task.env.options)
    if task.env.kind == "panda_gym":
        options["reward_type"] = "dense"
    elif task.env.kind == "robosuite":
        options["reward_shaping"] = True
    return dataclasses.replace(task.env, options=options)


@dataclass
class RLExpert:
    """A trained SB3 model and how it was made. `policy(opt, rng)` gives a demonstrator:
    deterministic actions, plus `opt.noise` (or uniform random actions for
    `fail="random"`) for lesser demonstrations."""

    model: Any
    algo: str
    steps: int
    seed: int
    action_space: Any
    train_seconds: float

    def policy(self, opt: Optimality, rng: np.random.Generator) -> Policy:
        space = self.action_space
        if opt.fail == "random":
            return lambda obs: space.sample()

        def act(obs: Any) -> Any:
            action, _ = self.model.predict(obs, deterministic=True)
            return int(action) if hasattr(space, "n") else np.asarray(action, dtype=np.float32)

        return noisy(act, space, opt.noise, rng)


def _sb3_kwargs(task: Any, algo: str) -> dict[str, Any]:
    learn = task.learn
    kwargs: dict[str, Any] = {
        "learning_rate": float(learn.lr),
        "gamma": float(learn.gamma),
        "policy_kwargs": {"net_arch": [int(n) for n in learn.net]},
    }
    if algo in ("sac", "tqc", "td3", "ddpg"):
        kwargs.update(
            batch_size=int(learn.batch),
            tau=float(learn.tau),
            learning_starts=int(learn.learning_starts),
            buffer_size=int(learn.replay_size),
        )
    elif algo in ("ppo", "a2c"):
        kwargs["n_steps"] = int(learn.n_steps)
        kwargs["ent_coef"] = float(learn.ent_coef)
        if algo == "ppo":  # minibatches of at most one rollout
            kwargs["batch_size"] = max(2, min(int(learn.batch), int(learn.n_steps)))
    return kwargs


def expert_rl(task: Any, steps: int, seed: int = 0, *, progress: bool = False) -> RLExpert:
    """Train the paper's kind of expert: the task's algorithm (`learn.algo`, with HER for
    goal environments when `learn.her`) and hyperparameters, on the dense reward
    (`dense_env_spec`), for `steps` environment steps. Demonstrations are then rolled out
    in the task's own environment (same observations, the task's reward)."""
    import time

    import torch
    from stable_baselines3 import A2C, DDPG, PPO, SAC, TD3, HerReplayBuffer

    from ..envs import make

    torch.set_num_threads(1)
    algos: dict[str, Any] = {"a2c": A2C, "ppo": PPO, "sac": SAC, "td3": TD3, "ddpg": DDPG}
    algo = str(task.learn.algo)
    if algo == "tqc":
        from sb3_contrib import TQC

        algos["tqc"] = TQC
    if algo not in algos:
        raise ValueError(f"the RL expert supports {', '.join(sorted(algos))}, not `{algo}`")
    with quiet_stdout():
        env = make(dense_env_spec(task), seed=seed)
    kwargs = _sb3_kwargs(task, algo)
    if task.env.goal_env:
        policy_name = "MultiInputPolicy"
        if task.learn.her and algo in ("sac", "tqc", "td3", "ddpg"):
            kwargs["replay_buffer_class"] = HerReplayBuffer
            kwargs["replay_buffer_kwargs"] = {"n_sampled_goal": 4, "goal_selection_strategy": "future"}
    else:
        policy_name = "MlpPolicy"
    model = algos[algo](policy_name, env, seed=seed, verbose=0, **kwargs)
    start = time.perf_counter()
    model.learn(total_timesteps=int(steps), progress_bar=False)
    if progress:
        print(f"RL expert: {algo} trained {steps} steps in {time.perf_counter() - start:.1f} s")
    return RLExpert(
        model=model,
        algo=algo,
        steps=int(steps),
        seed=int(seed),
        action_space=env.action_space,
        train_seconds=time.perf_counter() - start,
    )
