"""The simulation: plants (the analytic plant, MuJoCo), integrators, sensors, scenarios and their
reference trajectories, and the closed loop (simulation, with its compiled engines compiled_loop and
_mujoco_loop). Takes the arm model and the controllers; the controllers do not import it."""
