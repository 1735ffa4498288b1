"""`python -m rotorjax ...`: the `rotorjax` command."""

import sys

from rotorjax.cli import main

sys.exit(main())
