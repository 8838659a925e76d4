"""``python -m pfpendulum``: the same as the ``pfpendulum`` command."""

import sys

from .cli import main

sys.exit(main())
