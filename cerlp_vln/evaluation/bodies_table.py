"""What ``eval bodies`` is judged on, without the heavy imports of ``cross_embodiment`` (numba,
the batched simulator): the command line reads it at start-up, the evaluation runs by it."""

# The worlds of the table: seeded procedural ones, or furnished rooms of eval vln's seeds 0-299
# (train.sim_env kind "eval_rooms": never a training world), the wall with a doorway in half.
WORLDS = {"procedural": {"barn_like": 0.5, "clutter": 0.5}, "rooms": {"eval_rooms": 1.0}}
SUCCESS_M = 0.5    # an episode succeeds within this of its goal
