"""``python -m binpick`` is the same as the ``binpick`` command."""

import sys

from .cli import main

sys.exit(main())
