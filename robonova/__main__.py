"""``python -m robonova``: the ``robonova`` command."""

import sys

from .cli import main

sys.exit(main())
