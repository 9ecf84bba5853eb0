"""``python -m pneumatic_suspension.cli``: the ``pneumatic-suspension`` command."""
import sys

from . import main

sys.exit(main())
