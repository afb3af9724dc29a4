"""``python -m p5cli.cli``: the ``p5`` command."""

import sys

from . import main

main(sys.argv[1:])
