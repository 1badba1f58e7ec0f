"""``python -m gsh_fem``: the ``gsh-fem`` command (gsh_fem.cli)."""

import sys

from gsh_fem.cli import main

sys.exit(main())
