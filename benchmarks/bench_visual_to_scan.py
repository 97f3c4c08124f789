"""Visual-to-scan per tick vs. Alg. 2 written as a per-pixel loop (same run). Run: python benchmarks/bench_visual_to_scan.py"""

from cerlp_vln.evaluation.bench import run_all

if __name__ == "__main__":
    run_all(["visual_to_scan"])
