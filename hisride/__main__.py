"""``python -m hisride``: the same command line as ``hisride``."""
import sys

from .cli import main

sys.exit(main())
