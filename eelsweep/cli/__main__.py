"""``python -m eelsweep.cli``: the ``eelsweep`` command without the installed script."""

import sys

from . import main

sys.exit(main())
