import sys

from evobt.cli import main

sys.exit(main())
