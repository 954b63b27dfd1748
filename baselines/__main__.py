"""``python -m baselines``: the ``basket-throw`` command line (:mod:`baselines.cli`)."""

from baselines.cli import main

raise SystemExit(main())
