"""``python -m conbots_cli.cli``: the same as the ``conbots`` command."""

import sys

from conbots_cli.cli.app import main

sys.exit(main())
