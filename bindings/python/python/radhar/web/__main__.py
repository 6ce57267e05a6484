"""``python -m radhar.web [options]``: the same as ``radhar drive [options]``."""

import sys

from radhar.web import main

sys.exit(main())
