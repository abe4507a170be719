"""The `gym` anchor: the step of nnsmc's environment against Gymnasium's own MuJoCo environments of
similar size, each made by `gymnasium.make` (so with the same wrappers: the passive checker, the order
enforcer, the time limit) and stepped with random actions drawn beforehand (the `bench` extra).

`Reacher-v5` is a 2-joint planar arm (MuJoCo, 2 steps of 10 ms a step), `Pusher-v5` a 7-joint arm
pushing an object (5 steps of 10 ms); `nnsmc/ArmPayload-v0` (registered as nnsmc is imported) one 2 ms
control sample of the paper's 3-joint arm (its RK4 plant, sensors, payload changes and reward). A step's
time is what a learner pays; the simulated time per wall second is given beside it, since their steps
cover different times.
"""

from __future__ import annotations

import gymnasium as gym

from .timing import alternated, wall

ENVS = {"nnsmc": ("nnsmc/ArmPayload-v0", {}), "reacher": ("Reacher-v5", {}), "pusher": ("Pusher-v5", {})}


class Stepper:
    """An environment with its random actions, stepped in blocks; an episode's end resets it."""

    def __init__(self, env_id: str, kwargs: dict, steps: int) -> None:
        self.env = gym.make(env_id, **kwargs)
        self.env.action_space.seed(0)
        self.actions = [self.env.action_space.sample() for _ in range(steps)]
        self.env.reset(seed=0)
        inner = self.env.unwrapped          # Gymnasium's MuJoCo environments: dt; nnsmc's: its scenario's sample
        self.dt_s = float(inner.dt if hasattr(inner, "dt") else inner.scenario.sample_time_s)

    def block(self) -> float:
        """Wall time of one step, s, over the actions (resets included, which are rare)."""
        return wall(self._steps) / len(self.actions)

    def _steps(self) -> None:
        env = self.env
        for action in self.actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()


def compare(steps: int, rounds: int) -> dict:
    """Median step time of each environment over `rounds` alternated blocks of `steps` steps, and the
    ratios of the anchors' step times over nnsmc's (above 1: nnsmc's step is faster)."""
    steppers = {name: Stepper(env_id, kwargs, steps) for name, (env_id, kwargs) in ENVS.items()}
    for s in steppers.values():
        s.block()                                    # warm-up: kernels, caches
    step_us = {name: 1e6 * t for name, t in alternated({name: s.block for name, s in steppers.items()}, rounds).items()}
    rows = [{"env": ENVS[name][0], "step_us": us, "dt_s": steppers[name].dt_s,
             "realtime_factor": steppers[name].dt_s / (1e-6 * us), "step_over_nnsmc": us / step_us["nnsmc"]}
            for name, us in step_us.items()]
    for s in steppers.values():
        s.env.close()
    return {"steps_per_block": steps, "gymnasium": gym.__version__, "envs": rows}
