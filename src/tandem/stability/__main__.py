"""``python -m tandem.stability``: print the margins of the 1-D point model (limits.py)."""

from tandem.stability.limits_figure import main

raise SystemExit(main())
