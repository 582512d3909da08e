import sys

from drake_gh.cli import main

sys.exit(main())
