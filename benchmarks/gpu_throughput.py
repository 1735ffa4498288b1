"""Batched Campbell throughput on an accelerator (run on a machine with a GPU).

    python benchmarks/gpu_throughput.py [--speeds 1000] [--variants 1024]

Prints rotor-speed points per second for (a) one ACWW Campbell diagram and (b) a batch of
bearing-stiffness variants, naming the device. The isotropic and Hermitian paths use
`eigh`, which runs on GPUs; the general (damped) path needs `jnp.linalg.eig`, CPU only.
"""

from __future__ import annotations

import os

# BLAS single-threaded, as the ROSS side and the `rotorjax` command: on 2 shared cores
# OpenBLAS threads slow the small solves of these models by 10-100x (set before numpy loads)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import time

import jax
import jax.numpy as jnp

import rotorjax as rj

jax.config.update("jax_enable_x64", True)  # the benchmark's own process: float64 in its own jit too


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--speeds", type=int, default=1000)
    ap.add_argument("--variants", type=int, default=1024)
    args = ap.parse_args()
    dev = jax.devices()
    print(f"devices: {[d.device_kind for d in dev]} ({jax.default_backend()})")
    r = rj.examples.acww1000()
    rpm = jnp.linspace(0, 10000, args.speeds)
    for red in ("full", "auto"):
        c = rj.campbell(r, rpm, reduction=red)
        c.frequency_hz.block_until_ready()
        t = time.perf_counter()
        c = rj.campbell(r, rpm, reduction=red)
        c.frequency_hz.block_until_ready()
        dt = time.perf_counter() - t
        print(f"single Campbell ({c.method}): {args.speeds / dt:,.0f} speed points/s")
    k = 1e8 * jnp.exp(0.2 * jax.random.normal(jax.random.PRNGKey(0), (args.variants,)))
    samples = {"bearing.lower.kxx,bearing.lower.kyy": k}
    rj.batch_campbell(r, {kk: v[:8] for kk, v in samples.items()}, rpm, chunk_size=8)
    t = time.perf_counter()
    rj.batch_campbell(r, samples, rpm, chunk_size=min(args.variants, 256))
    dt = time.perf_counter() - t
    print(f"batch of {args.variants} variants: {args.variants * args.speeds / dt:,.0f} rotor-speed points/s")


if __name__ == "__main__":
    main()
