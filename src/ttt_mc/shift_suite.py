"""``python -m ttt_mc.shift_suite SWEEP_FOLDER``: see :mod:`ttt_mc.experiments.shift_suite`."""

import sys

from ttt_mc.experiments.shift_suite import main

if __name__ == "__main__":
    sys.exit(main())
