"""Does this JAX deadlock in batched LAPACK kernels on the CPU? (why pyproject.toml leaves out 0.10.x)

jaxlib 0.10.2 runs batched trsm/potrf/syevd through `jax::ParallelBatchMap`, which waits on XLA's
intra-op thread pool; two such kernels scheduled at once can block every pool thread. This script
is the minimal reproducer: one jitted program with two independent vmapped batches of
cholesky + solve_triangular + eigh (random SPD matrices, 64 x 40 x 40), run 50 times. Each run is a
child process. A child counts as hung when it is unfinished and has used less than 0.2 s of CPU
in the last --idle seconds (a deadlocked process sleeps; a slow one on a loaded machine still
gets its share), or when it passes --limit.

    python benchmarks/jax_batched_lapack_deadlock.py [--runs 10] [--idle 20] [--limit 600] [--json FILE]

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


def _cpu_seconds(pid: int) -> float:
    """User + system CPU of a process and its threads (Linux /proc), in seconds."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _run_child(seed: int, idle: float, limit: float) -> bool:
    """True when the child finished, False when it hung (killed); a failure stops the script."""
    p = subprocess.Popen([sys.executable, "-c", CHILD, str(seed)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    start, marks = time.perf_counter(), []
    while p.poll() is None:
        time.sleep(1.0)
        try:
            marks.append((time.perf_counter(), _cpu_seconds(p.pid)))
        except (OSError, IndexError):  # finished between poll and read
            continue
        old = [c for s, c in marks if s <= marks[-1][0] - idle]
        if (old and marks[-1][1] - old[-1] < 0.2) or time.perf_counter() - start > limit:
            p.kill()
            p.wait()
            return False
    if p.returncode != 0:
        raise SystemExit(f"run {seed} failed (exit {p.returncode}): {p.stderr.read()[-500:]}")
    return True


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--idle", type=float, default=20.0, help="seconds without CPU use that make a run hung")
    ap.add_argument("--limit", type=float, default=600.0, help="seconds before any run counts as hung")
    ap.add_argument("--json", default=str(Path(__file__).parent / "results" / "jax_batched_lapack_deadlock.json"))
    args = ap.parse_args(argv)
    import jax
    import jaxlib

    hung, seconds = 0, []
    for seed in range(args.runs):
        t = time.perf_counter()
        if _run_child(seed, args.idle, args.limit):
            seconds.append(round(time.perf_counter() - t, 2))
        else:
            hung += 1
    entry = {
        "jax": jax.__version__,
        "jaxlib": jaxlib.__version__,
        "python": sys.version.split()[0],
        "runs": args.runs,
        "hung": hung,
        "idle_s": args.idle,
        "limit_s": args.limit,
        "finished_s": seconds,
        "date": time.strftime("%Y-%m-%d"),
    }
    path = Path(args.json)
    doc = json.loads(path.read_text()) if path.exists() else {}
    doc[jax.__version__] = entry
    path.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    print(f"jax {jax.__version__}: {hung} of {args.runs} runs hung (idle {args.idle:.0f} s, limit {args.limit:.0f} s)")


if __name__ == "__main__":
    main()
