"""``python -m hx.study``: the study runner's command line (:mod:`hx.study.cli`)."""
import sys

from hx.study.cli import main

sys.exit(main())
