import sys

from motive.cli.main import main

sys.exit(main())
