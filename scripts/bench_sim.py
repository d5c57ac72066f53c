"""Benchmark: batched pushing simulator throughput (env-steps/s), and VMAS's transport as a peer.

One env-step is one control step of one episode: for pushing, 5 dynamics substeps plus the
event-triggered masking and observation build. Prints a markdown table of the median of
``--repeats`` timed runs per configuration.

    python scripts/bench_sim.py               # eager and torch.compile'd, B = 1, 64, 1024, 4096
    python scripts/bench_sim.py --no-compile  # skip the ~1 min compilation
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch
from et_core.bench.sim import time_pushing


# The peer (VMAS, optional: not a dependency of et_core) is measured here, not in the package.
def time_vmas_transport(batch: int, steps: int, repeats: int) -> float | None:
    try:
        import vmas
    except ImportError:
        return None
    env = vmas.make_env("transport", num_envs=batch, device="cpu", continuous_actions=True, seed=0)
    env.reset()
    generator = torch.Generator().manual_seed(0)
    actions = [torch.rand(batch, 2, generator=generator) * 2 - 1 for _ in range(env.n_agents)]
    for _ in range(3):
        env.step(actions)
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(steps):
            env.step(actions)
        rates.append(batch * steps / (time.perf_counter() - start))
    return statistics.median(rates)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", default="1,64,1024,4096")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=torch.get_num_threads())
    parser.add_argument("--no-compile", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    batches = [int(b) for b in args.batches.split(",")]
    print(f"torch {torch.__version__}, {args.threads} intra-op threads, median of {args.repeats}")
    print()
    print("| B | pushing eager [env-steps/s] | pushing compiled [env-steps/s] |")
    print("|---:|---:|---:|")
    results = {}
    for batch in batches:
        steps = 200 if batch <= 64 else 40
        eager = time_pushing(batch, False, steps, args.repeats)
        # Compilation (~1 min per batch size) only pays at large B.
        compiled = (
            None
            if args.no_compile or batch < 1024
            else time_pushing(batch, True, steps, args.repeats)
        )
        results[batch] = (eager, compiled)
        compiled_text = f"{compiled:,.0f}" if compiled else "-"
        print(f"| {batch} | {eager:,.0f} | {compiled_text} |", flush=True)
    if 1024 in results:
        vmas_rate = time_vmas_transport(1024, 40, args.repeats)
        print()
        if vmas_rate is None:
            print("VMAS not installed: no peer comparison")
        else:
            best = max(r for r in results[1024] if r)
            print("| B = 1024 | env-steps/s | ratio to VMAS |")
            print("|---|---:|---:|")
            print(f"| VMAS transport (1 substep) | {vmas_rate:,.0f} | 1.00 |")
            print(f"| ours, pushing (5 substeps), best | {best:,.0f} | {best / vmas_rate:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
