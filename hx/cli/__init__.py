"""The command line: ``hx-run`` (``main``; ``python -m hx.cli``), its help page, the check of unknown
override keys (``overrides``), start-up validation (``validation``) and ``hx-watch`` (``watch``)."""
