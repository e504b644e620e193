"""``python -m tandem.stability``: print the margins of the 1-D point model (limits.py)."""

from tandem.stability.limits import _main

raise SystemExit(_main())
