"""The Ray engine of `rotorjax.identify.fleet` (``engine="ray"``): every chunk of machines is
one Ray task (`MAX_RETRIES` retries when its worker process dies), fitted by the same batched
code as the local engine in the worker's own process; the driver yields each chunk's results
as it lands (the caller writes them), so a finished machine is never lost.

The references (one full single-machine identification per record shape) are fitted on the
driver first and handed to every task, so the workers only run the batched fit. Record
files must be readable where the workers run (a shared filesystem, or a local cluster).
Ray is an optional extra (``pip install -e ".[ray]"``), imported only here.
"""

from __future__ import annotations

from ._fleet_fit import Template, reference
from ._fleet_manifest import FleetError

#: retries of a chunk whose worker died
MAX_RETRIES = 3


class RayMissing(FleetError):
    """--engine ray without Ray installed."""


def _ray():
    try:
        import ray
    except ImportError:
        raise RayMissing('--engine ray needs Ray: pip install -e ".[ray]"') from None
    return ray


def _chunk(args):
    """One task: fit a chunk's records in this worker (Templates are kept per worker)."""
    import jax

    jax.config.update("jax_enable_x64", True)
    from ._fleet_fit import fit_records

    key, number, data, tname, tbase, base, first, refs, recs, options, search, hook, pad_to = args
    if hook is not None:
        hook(number)
    t = _TEMPLATES.get(key)
    if t is None:
        t = _TEMPLATES[key] = Template(data, tname, tbase, base, first)
    for k, v in refs.items():
        t.references.setdefault(k, v)
    return number, fit_records(t, recs, options, search=search, pad_to=pad_to)


_TEMPLATES = {}


def run_chunks(man, template, chunks, options, *, address=None, workers=None, search=True, hook=None, pad_to=1):
    """Yield (chunk number, [RecordFit]) as the chunks' tasks finish (any order)."""
    ray = _ray()
    # the references on the driver: every shape of the records to fit, once
    for _, recs in (m for ch in chunks for m in ch):
        for rec in recs:
            got = template.load(rec)
            if not isinstance(got, str) and got[2] not in template.references:
                reference(template, got[2], rec, got[0])
    started = False
    if not ray.is_initialized():
        kw = {"address": address} if address else {"num_cpus": workers}
        ray.init(include_dashboard=False, log_to_driver=False, ignore_reinit_error=True, **kw)
        started = True
    try:
        task = ray.remote(max_retries=MAX_RETRIES, num_cpus=1)(_chunk)
        first = template.first
        refs = dict(template.references)
        key = str(man.study)
        pending = [
            task.remote(
                (
                    key,
                    k,
                    template.data,
                    template.name,
                    template.base,
                    template.manifest_base,
                    first,
                    refs,
                    [r for _, rs in ch for r in rs],
                    options,
                    search,
                    hook,
                    pad_to,
                )
            )
            for k, ch in enumerate(chunks)
        ]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            yield ray.get(ready[0])
    finally:
        if started:
            ray.shutdown()


__all__ = ["MAX_RETRIES", "RayMissing", "run_chunks"]
