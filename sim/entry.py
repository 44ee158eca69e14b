"""The `auvsim` console script. It imports the command line (MuJoCo, numpy, pydantic: most
of a second) only once it can answer a Ctrl-C during that import with its usual one line and
exit code instead of a traceback. (Importing any module of `sim.cli` imports all of it, so the
exit code is computed here as the CLI's is: 128 + the signal's number.)"""

from __future__ import annotations

import signal
import sys


def main() -> int:
    try:
        from sim.cli import main as cli_main
    except KeyboardInterrupt:
        print("auvsim: interrupted", file=sys.stderr)
        return 128 + signal.SIGINT
    return cli_main()
