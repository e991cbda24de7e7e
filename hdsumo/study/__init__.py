"""A whole study: the protocol (``protocol``, ``protocol_checks``) and its stages (``experiment``),
training jobs on Ray (``ray_training``) or on local processes (``local_training``), the paper's Table 3
(``paper_table``), the report (``report``, ``report_figures``) and its videos.

May import: :mod:`hdsumo.common`, :mod:`hdsumo.datatypes`, :mod:`hdsumo.sim`, :mod:`hdsumo.converters`,
:mod:`hdsumo.env`, :mod:`hdsumo.data`, :mod:`hdsumo.agents`, :mod:`hdsumo.eval`.
"""
