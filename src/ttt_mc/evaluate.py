"""``python -m ttt_mc.evaluate run=RUN_FOLDER``: see :mod:`ttt_mc.evaluation.cli`."""

import sys

from ttt_mc.evaluation.cli import main

if __name__ == "__main__":
    sys.exit(main())
