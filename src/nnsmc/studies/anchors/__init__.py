"""nnsmc's speed as ratios against what a user would pick instead, measured side by side in one process,
alternating, on the same arm (docs/PERFORMANCE.md, "Against the anchors"), by section:

- `calls`: the public dynamics and kinematics functions against Pinocchio's equivalents;
- `loop`: the compiled closed loop against a Python loop over `mujoco.mj_step` and `mujoco.rollout`,
  and the integration error of the plant behind it (section `accuracy`);
- `pytorch`: one NNSMC step against the same step written in PyTorch (the `bench` extra);
- `environments`: the Gymnasium environment's step against Gymnasium's own MuJoCo environments (the
  `bench` extra);
- `report`: the sections run in order, their tables, and the ratios worse than a baseline's.
- `timing`: the alternated measure every section (and nnsmc bench, benchmarks/against.py) takes.

`nnsmc bench --anchors` and benchmarks/anchors.py run them.
"""
