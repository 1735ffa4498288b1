"""Do batched LAPACK kernels stall (deadlock) on the CPU with this JAX? (why pyproject.toml leaves out 0.10.x)

jaxlib 0.10.2 runs batched trsm/potrf/syevd through `jax::ParallelBatchMap`, which waits on XLA's
intra-op thread pool; two such kernels scheduled at once can block every pool thread. This script
is the minimal reproducer: one jitted program with two independent vmapped batches of
cholesky + solve_triangular + eigh (random SPD matrices, 64 x 40 x 40), run 50 times. Each run is a
child process; one that has not finished after --limit seconds (default 60, ten times what the
unaffected versions need on an idle 2-core machine) is killed and counted as stalled. Thread-pool
waits degrade with oversubscription, so run it on an otherwise idle machine: the 1-minute load
average before each run is recorded with its time.

    python benchmarks/jax_batched_lapack_deadlock.py [--runs 10] [--limit 60] [--json FILE]

Run it with each Python that has the JAX to test (a venv per version); results are appended by
version to the JSON file (default benchmarks/results/jax_batched_lapack_deadlock.json).
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

CHILD = r"""
import sys
import jax
jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp
from jax.scipy.linalg import solve_triangular

def one(a, b):
    l = jnp.linalg.cholesky(a)
    x = solve_triangular(l, b, lower=True)
    w = jnp.linalg.eigh(b @ b.T + a)[0]
    y = solve_triangular(l.T, x, lower=False)
    return w.sum() + y.sum()

@jax.jit
def f(a, b, c, d):
    return jax.vmap(one)(a, b) + jax.vmap(one)(c, d)

n, B = 40, 64
k = jax.random.split(jax.random.PRNGKey(int(sys.argv[1])), 4)
def spd(key):
    m = jax.random.normal(key, (B, n, n))
    return m @ jnp.swapaxes(m, -1, -2) + n * jnp.eye(n)
a, c = spd(k[0]), spd(k[1])
b, d = jax.random.normal(k[2], (B, n, n)), jax.random.normal(k[3], (B, n, n))
for _ in range(50):
    f(a, b, c, d).block_until_ready()
print(jax.__version__)
"""


def _run_child(seed: int, limit: float) -> float | None:
    """Wall seconds of one run, or None when it passed the limit (killed)."""
    t = time.perf_counter()
    try:
        p = subprocess.run([sys.executable, "-c", CHILD, str(seed)], capture_output=True, text=True, timeout=limit)
    except subprocess.TimeoutExpired:
        return None
    if p.returncode != 0:
        raise SystemExit(f"run {seed} failed (exit {p.returncode}): {p.stderr[-500:]}")
    return round(time.perf_counter() - t, 2)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--limit", type=float, default=60.0, help="seconds after which a run counts as stalled")
    ap.add_argument("--json", default=str(Path(__file__).parent / "results" / "jax_batched_lapack_deadlock.json"))
    args = ap.parse_args(argv)
    import jax
    import jaxlib

    runs = []
    for seed in range(args.runs):
        load = round(os.getloadavg()[0], 2)
        runs.append({"seed": seed, "load_1min_before": load, "wall_s": _run_child(seed, args.limit)})
    stalled = sum(r["wall_s"] is None for r in runs)
    entry = {
        "jax": jax.__version__,
        "jaxlib": jaxlib.__version__,
        "python": sys.version.split()[0],
        "runs": args.runs,
        "stalled": stalled,
        "limit_s": args.limit,
        "each": runs,
        "date": time.strftime("%Y-%m-%d"),
    }
    path = Path(args.json)
    doc = json.loads(path.read_text()) if path.exists() else {}
    doc[jax.__version__] = entry
    path.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    print(f"jax {jax.__version__}: {stalled} of {args.runs} runs stalled (limit {args.limit:.0f} s)")


if __name__ == "__main__":
    main()
