#!/usr/bin/env bash
# Create (idempotently) a separate Python 3.13 virtual environment holding
# ROSS (ross-rotordynamics), the reference rotordynamics package that the
# scripts in benchmarks/ross/ run against.  rotorjax itself does not need it.
#
#   ROSS_VENV     where the venv goes  (default: $HOME/.cache/rotorjax/ross-venv)
#   ROSS_VERSION  ross-rotordynamics version (default: 3.1.0; needs Python >= 3.13)
#   ROSS_PYTHON   interpreter to build the venv with (default: pyenv's 3.13)
#
# The last line printed is the venv's python, e.g.
#   ROSS_PY=$(bash benchmarks/ross/setup_ross_env.sh | tail -n 1)
#   "$ROSS_PY" benchmarks/ross/make_reference.py
set -euo pipefail

ROSS_VENV="${ROSS_VENV:-$HOME/.cache/rotorjax/ross-venv}"
ROSS_VERSION="${ROSS_VERSION:-3.1.0}"

log() { echo "[setup_ross_env] $*" >&2; }

find_python313() {
    if [[ -n "${ROSS_PYTHON:-}" ]]; then
        echo "$ROSS_PYTHON"
        return 0
    fi
    local prefix cand
    if command -v pyenv >/dev/null 2>&1; then
        if prefix=$(pyenv prefix 3.13 2>/dev/null) && [[ -x "$prefix/bin/python" ]]; then
            echo "$prefix/bin/python"
            return 0
        fi
    fi
    for cand in "${PYENV_ROOT:-$HOME/.pyenv}"/versions/3.13*/bin/python \
                /root/.pyenv/versions/3.13*/bin/python; do
        if [[ -x "$cand" ]]; then
            echo "$cand"
            return 0
        fi
    done
    if command -v python3.13 >/dev/null 2>&1; then
        command -v python3.13
        return 0
    fi
    return 1
}

venv_py="$ROSS_VENV/bin/python"

installed_version() {
    "$venv_py" - <<'PY' 2>/dev/null
from importlib.metadata import version
print(version("ross-rotordynamics"))
PY
}

venv_ok() {
    [[ -x "$venv_py" ]] || return 1
    "$venv_py" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 13) else 1)' 2>/dev/null || return 1
}

if venv_ok && [[ "$(installed_version || true)" == "$ROSS_VERSION" ]]; then
    log "ross-rotordynamics $ROSS_VERSION already installed in $ROSS_VENV"
else
    if ! venv_ok; then
        base_py=$(find_python313) || {
            log "no Python 3.13 found (tried ROSS_PYTHON, 'pyenv prefix 3.13', ~/.pyenv/versions/3.13*, python3.13)"
            exit 1
        }
        log "creating venv $ROSS_VENV with $base_py ($("$base_py" --version 2>&1))"
        rm -rf "$ROSS_VENV"
        mkdir -p "$(dirname "$ROSS_VENV")"
        "$base_py" -m venv "$ROSS_VENV"
    fi
    log "installing ross-rotordynamics==$ROSS_VERSION"
    "$venv_py" -m pip install --quiet "ross-rotordynamics==$ROSS_VERSION"
    got=$(installed_version || true)
    if [[ "$got" != "$ROSS_VERSION" ]]; then
        log "expected ross-rotordynamics $ROSS_VERSION, found '${got}'"
        exit 1
    fi
fi

echo "$venv_py"
