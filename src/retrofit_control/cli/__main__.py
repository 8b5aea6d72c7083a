"""``python -m retrofit_control.cli``: the ``retrofit`` command."""

import sys

from retrofit_control.cli import main

sys.exit(main())
