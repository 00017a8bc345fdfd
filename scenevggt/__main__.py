import sys

from scenevggt.cli import main

sys.exit(main())
