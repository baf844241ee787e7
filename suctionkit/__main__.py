import sys

from suctionkit.cli import main

sys.exit(main())
