"""The study protocols shipped with hdsumo, installed as the package ``hdsumo.protocols`` (its ``*.toml``
files): ``hdsumo experiment NAME`` reads them through importlib.resources (:mod:`hdsumo.study.protocol`)."""
