"""Review of logs: pure analysis and the tables, exports, plots and reports built on it.

``analysis`` and ``metrics`` are pure functions of arrays (ERA poles, FRF, ISO 2631 weightings,
N_MV, Sperling); ``logmetrics`` applies them to logs; ``tables`` (review, compare, modes),
``export``, ``plot``, ``report``, ``identify`` and ``flagship`` are what the commands print.
"""
