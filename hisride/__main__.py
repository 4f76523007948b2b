"""``python -m hisride``: the same command line as ``hisride``."""
import sys

try:
    from .cli import main
except KeyboardInterrupt:   # Ctrl-C during the imports, before main() can catch it
    print("hisride: interrupted", file=sys.stderr)
    sys.exit(130)

sys.exit(main())
