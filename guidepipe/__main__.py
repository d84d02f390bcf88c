"""``python -m guidepipe STAGE ...``: the same command as the ``guidepipe`` script."""

import sys

from guidepipe.cli import main

if __name__ == "__main__":
    sys.exit(main())
