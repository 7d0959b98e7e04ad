"""python -m app.bench.beyond [--scenes N] [--first-seed N]"""

import sys

from app.bench.beyond import main

sys.exit(main())
