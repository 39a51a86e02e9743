"""``python -m tsunami2d_client submit | status | fetch | cancel`` (see :mod:`.cli`)."""

from .cli import main

raise SystemExit(main())
