"""Analysis: the paper's tables and curves rebuilt from the MLflow store, beside the published numbers.

- :mod:`hx.analysis.store`: find runs (by sweep, method, env, seed, experiment) and metric histories;
- :mod:`hx.analysis.aggregate`: mean, sample std and count over seeds; mean +- std curves;
- :mod:`hx.analysis.paper`: the supplement's Tables 1 and 2, as data, with their source;
- :mod:`hx.analysis.paper_tables`: Table 1 and Table 2; :mod:`hx.analysis.chain_coverage_table`: the chain's
  table; both render through :mod:`hx.analysis.table_format` (terminal, Markdown, CSV);
- :mod:`hx.analysis.curves`: supplement-style curves (matplotlib, Agg);
- :mod:`hx.analysis.settings`: what tells a method's runs apart beside their seed, so that no report
  counts two settings as two seeds; :mod:`hx.analysis.selection`: the runs a command reads;
- :mod:`hx.analysis.report`: the ``hx-report`` command.

The submodules are imported on use (``from hx.analysis import paper_tables``), so that importing this
package stays cheap.
"""
