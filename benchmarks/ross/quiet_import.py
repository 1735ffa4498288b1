"""Importing ROSS quietly (shared by the scripts in this folder, which run in ROSS's own
environment; import after the BLAS thread variables are set)."""

import contextlib
import io
import os
import sys
import warnings


@contextlib.contextmanager
def quiet_import():
    """ross imports ccp/CoolProp, which prints a REFPROP banner straight to file
    descriptor 1 (and warns); silence both so stdout stays machine-readable."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
