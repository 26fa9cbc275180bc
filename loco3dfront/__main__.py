"""`python -m loco3dfront ...`"""

from loco3dfront.cli import main

raise SystemExit(main())
