"""The core: what every layer of hx may use and which uses nothing of hx above it - the config's
reading (``config``), the user's config directories (``searchpath``), the parameter rules (``params``),
the transition buffer, the generators' state (``rng_state``), checkpoint files (``checkpoint``), the
non-finite-loss check (``nonfinite``), the console logger (``console``), seeding and devices
(``utils``), the metric sink (``sinks``)."""
