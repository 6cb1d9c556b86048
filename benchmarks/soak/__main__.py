"""`python -m benchmarks.soak`: see `benchmarks.soak.cli`."""

import sys

from benchmarks.soak.cli import main

sys.exit(main())
