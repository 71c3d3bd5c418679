"""``python -m optframe.studies run FILE ...``: the ``optframe study`` commands on their own."""

from .cli import main

raise SystemExit(main())
