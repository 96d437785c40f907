import sys

from pc_host.cli import main

sys.exit(main())
