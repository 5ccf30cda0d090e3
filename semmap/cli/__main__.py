"""``python -m semmap.cli``: the ``semmap`` command."""
import sys

from .entry import main

sys.exit(main())
