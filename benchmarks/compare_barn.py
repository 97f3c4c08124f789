"""Two `eval barn --json` results on the same trials, compared trial by trial.

Prints each file's SR / CR / TO and, over the trials both hold (world, run), how many only A
reached and how many only B reached, with the two-sided sign test (scipy's exact binomial test)
on those: whether the difference in success could be chance. Pairs of files (one per seed) are
pooled.

    python benchmarks/compare_barn.py A_seed0.json B_seed0.json [A_seed1.json B_seed1.json ...]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def outcomes(path: str) -> tuple[dict, dict]:
    """The summary and {(world, run): status} of one `eval barn --json` file."""
    try:
        data = json.loads(Path(path).read_text())
        return data["summary"], {(t["world"], t["run"]): t["status"] for t in data["trials"]}
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
        print(f"compare_barn: {path}: not an eval barn --json result ({exc})", file=sys.stderr)
        raise SystemExit(2) from None


def main() -> int:
    from scipy.stats import binomtest

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", metavar="A B", help="pairs of eval barn --json files, A then B")
    args = ap.parse_args()
    if len(args.files) % 2:
        ap.error("give the files in pairs: A B [A B ...]")
    only_a = only_b = 0
    for a, b in zip(args.files[::2], args.files[1::2]):
        (sa, ta), (sb, tb) = outcomes(a), outcomes(b)
        common = ta.keys() & tb.keys()
        if not common:
            print(f"compare_barn: {a} and {b} share no trial (world, run)", file=sys.stderr)
            return 2
        x = sum(ta[k] == "success" != tb[k] for k in common)
        y = sum(tb[k] == "success" != ta[k] for k in common)
        only_a, only_b = only_a + x, only_b + y
        for name, s in ((a, sa), (b, sb)):
            print(f"{name}: SR {100 * s['sr']:.1f}%  CR {100 * s['cr']:.1f}%  TO {100 * s['to']:.1f}%")
        print(f"  {len(common)} common trials: only A reached {x}, only B reached {y}")
    n = only_a + only_b
    p = binomtest(only_a, n).pvalue if n else 1.0
    print(f"pooled: only A {only_a}, only B {only_b}, sign test p = {p:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
