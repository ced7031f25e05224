"""The store: MLflow tracking (``tracking``: the run hx logs to, retries, URIs), hx's own MLflow
server on PostgreSQL (``server``, ``hx-server``) and moving runs between stores (``migrate``)."""
