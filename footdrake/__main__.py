import sys

from footdrake.cli import main

sys.exit(main())
