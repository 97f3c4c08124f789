"""MuJoCo render time per camera vs mujoco.Renderer (same run). Run: python benchmarks/bench_render.py"""

from cerlp_vln.evaluation.bench import print_table
from cerlp_vln.sim.render_bench import bench_render

if __name__ == "__main__":
    print_table("render per camera, RGB + metric depth + object ids (DMR1 cameras, a generated room); "
                "reference = mujoco.Renderer, three passes", bench_render())
