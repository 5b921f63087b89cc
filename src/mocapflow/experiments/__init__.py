"""Reproducible experiments built as data-flow graphs: the paper's Tables 1 and 2 and beyond.

:mod:`mocapflow.experiments.graphs` builds the graphs (also saved under
``examples/graphs/`` for ``mocapflow run``); :mod:`mocapflow.experiments.paper`
runs them and writes the report.
"""
