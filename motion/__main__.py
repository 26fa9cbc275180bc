"""`python -m motion ...`"""

from motion.cli import main

raise SystemExit(main())
