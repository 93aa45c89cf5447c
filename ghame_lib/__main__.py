"""``python -m ghame_lib``: the command-line interface (see :mod:`ghame_lib.cli`)."""

import sys

try:
    from ghame_lib.cli import main

    status = main()
except KeyboardInterrupt:  # Ctrl-C while the library is still being imported
    print("interrupted", file=sys.stderr)
    status = 130
raise SystemExit(status)
