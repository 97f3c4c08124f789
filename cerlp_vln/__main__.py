import sys

from cerlp_vln.cli import main

sys.exit(main())
