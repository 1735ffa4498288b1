"""Figures: the library leaves the user's matplotlib backend alone; the CLI draws with Agg."""

import subprocess
import sys


def test_importing_plots_keeps_the_backend():
    code = (
        "import matplotlib; matplotlib.use('svg')\n"
        "import rotorjax.plots\n"
        "import matplotlib.pyplot as plt\n"
        "assert matplotlib.get_backend().lower() == 'svg', matplotlib.get_backend()\n"
        "fig, ax = plt.subplots(); print(type(fig.canvas).__name__)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "FigureCanvasSVG", out.stdout


def test_cli_draws_with_agg(tmp_path):
    # main() sets MPLBACKEND=Agg unless the user chose one
    run = lambda env: subprocess.run(
        [
            sys.executable,
            "-c",
            "import os, rotorjax.cli as c\ntry:\n    c.main(['modes', 'nonexistent.toml'])\nexcept "
            "SystemExit:\n    pass\nprint(os.environ.get('MPLBACKEND'))",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    import os

    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    assert run(env).stdout.strip().splitlines()[-1] == "Agg"
    assert run(dict(env, MPLBACKEND="svg")).stdout.strip().splitlines()[-1] == "svg"
