"""``python -m hx.cli``: hx-run."""
from hx.cli.main import main

main()
