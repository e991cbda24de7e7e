"""What every layer shares and nothing of hdsumo's own: atomic writes, bounds and input checks, the folders
hdsumo reads and writes, deprecations, the bootstrap statistics, the errors raised across layers.

May import: nothing of hdsumo (only the standard library, numpy and pandas).
"""
