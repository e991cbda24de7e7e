"""What every layer shares and nothing of hdsumo's own: atomic writes (``atomic``), bounds and input checks
(``checks``), the folders hdsumo reads and writes (``paths``), the defaults several layers start from
(``defaults``), deprecations, the bootstrap statistics (``stats``), the errors raised across layers
(``errors``).

May import: nothing of hdsumo (only the standard library, numpy and pandas).
"""
