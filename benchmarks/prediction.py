"""K = 20 Monte Carlo samples of the shipped predictor: one batched pass vs 20 sequential passes.

Run: ``python benchmarks/prediction.py [--samples 20] [--repeats 20] [--threads 1]``. Prints JSON on
stdout (times in s, the sequential/batched ratio) and a line on stderr.
"""

from __future__ import annotations

import argparse

import torch

from hrcplan.human.evaluation import inference_timing
from hrcplan.human.motions import OBSERVED_STEPS, synthetic_motion
from hrcplan.human.predictor import load_shipped
from hrcplan.io import console, emit_json


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    observed = synthetic_motion("A", seed=args.seed)[100 - OBSERVED_STEPS:100]
    timing = inference_timing(load_shipped(), observed, args.samples, args.repeats, args.seed)
    console.print(f"K = {args.samples}: batched {timing['batched_s'] * 1e3:.1f} ms, sequential "
                  f"{timing['sequential_s'] * 1e3:.1f} ms, ratio {timing['speedup']:.1f}x")
    emit_json({"schema": "hrcplan.bench.prediction/1", "samples_k": args.samples, "repeats": args.repeats,
               "threads": args.threads, **timing})


if __name__ == "__main__":
    main()
