"""hx: model-based exploration experiments."""
