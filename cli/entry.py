"""The ``burnbake`` console script: the signal handlers first, then the command line.

Only the standard library is imported before the handlers are in place, so a SIGINT or
SIGTERM at any moment of a run ends it with exit 1 and one line (burnbake.base.interrupt).
"""

import os
import sys
import warnings

from burnbake.base import interrupt


def main(argv=None):
    interrupt.install()  # never restored: this process ends with the run
    if not os.environ.get("BURNBAKE_DEBUG"):
        # a library's warning (numpy's RuntimeWarning, numba's) is lines of noise on a
        # product's stderr; burnbake says what matters in its own one-line messages
        warnings.simplefilter("ignore")
    try:
        with interrupt.deferred():  # click and the CLI module load without being torn
            from burnbake.cli.main import main as cli_main
        cli_main(argv)
    except interrupt.Interrupted as e:  # during the import; run() reports the rest
        sys.stderr.write(f"burnbake: {interrupt.describe(e.signum)}\n")
        sys.exit(1)
    finally:
        interrupt.mute()


if __name__ == "__main__":
    main()
