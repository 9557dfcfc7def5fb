"""``python -m timbertwin`` = the ``timbertwin`` command."""

import sys

from timbertwin.cli import main

sys.exit(main())
